"""The edges: units, frames, wire formats (X-Plane DATA, MAVLink packing, trajectory.csv,
flight.tlog), TOML files, sockets and the OS plumbing of processes. `python -m
bridge.launch` and `python -m bridge.bench` are thin entries into the application."""
