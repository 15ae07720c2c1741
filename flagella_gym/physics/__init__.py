"""Physics: motor kinetics, linear stability, the isolated element, the RD and swimmer models."""
