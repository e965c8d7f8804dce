"""The master side of the bench: the drivers that talk CANopen to every node over one CAN bus.

A single-threaded network (frame pump, SYNC, NMT, heartbeats, EMCY) with a blocking SDO client
and PDO remapping carries one driver per node: a vendor-neutral CiA 402 drive with the EPOS4's
deviations in a subclass, a slider axis in metres on top of a drive, the CiA 406 encoder and
the CiA 404 force sensor, and the interface of a motion-capture tracker. Drivers work in SI,
check every command against safety limits before it reaches the bus, raise typed errors with
one-line messages, and are what the runtime and the procedures see through the protocols of
`drivers.interfaces`. They use only `protocols` and python-can, never the simulator.
"""
