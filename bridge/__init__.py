"""The SIL bridge: JSBSim sim nodes behind an X-Plane-style UDP link, and the launcher."""
