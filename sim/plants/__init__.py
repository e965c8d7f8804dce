"""The physics behind the virtual devices, one plant per bench, each implementing
sim.plant.Plant in SI units: `free_motor` (unloaded motor shafts, the single-drive bench),
`vsa` (the VSA-HD variable stiffness actuator) and `cable` (the elastic mobile cable robot).
Plants take their true parameters from `models` and never see the bus.
"""
