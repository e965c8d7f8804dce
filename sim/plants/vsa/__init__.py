"""sim.plants.vsa."""
