"""DSMC of the Boltzmann–Lorentz equation: independent tracer trajectories in an HCS bath."""
