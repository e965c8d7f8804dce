"""sim.canopen."""
