"""sim.epos."""
