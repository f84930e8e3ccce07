"""Vehicle models: one folder per vehicle with its JSBSim XML and its control spec."""
