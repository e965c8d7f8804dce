"""The simulated bench: virtual CANopen devices and the plants behind them.

Everything here answers on a python-can bus exactly as the hardware would, so the drivers and
procedures cannot tell a simulated bench from a real one: `canopen` is the slave-side CANopen
engine, `cia402` a vendor-neutral CiA 402 servo drive, `epos` the maxon EPOS4 on top of it,
`sensors` the encoder and force-sensor nodes, `plants` the physics (free motors, the VSA-HD,
the cable robot) behind the `plant.Plant` protocol, `faults` injected failures, and
`simbench.SimBench` runs them all in lock-step with SYNC. It uses `models` and `protocols`,
never `drivers`.
"""
