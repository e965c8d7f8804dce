"""The composition root and the `bench` command: it reads a run's config, opens the bus (or
builds the simulated bench in-process), builds the drivers, runs the SYNC clock and a
procedure, and writes everything a run leaves (results, signals, trace, recording, log,
report, index). It is the only layer that may import every other one; `bench.benches` holds
the benches (their wiring of nodes, plant and simulated devices, and their shipped configs).
"""
