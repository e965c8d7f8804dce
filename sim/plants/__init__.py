"""sim.plants."""
