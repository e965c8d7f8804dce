"""sim.plants.cable."""
