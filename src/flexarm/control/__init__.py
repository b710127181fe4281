"""Controllers: trajectories, target impedance (Block II), APIDSMC + DO (Block IV), baselines."""
