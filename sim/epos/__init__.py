"""The simulated maxon EPOS4: `drive.VirtualEpos4` is the CiA 402 drive of sim.cia402 with the
EPOS4's quirks (rated torque in micro-N m, the motor-data current limit without 0x6072,
software limits that fault) and `homing` adds its current-threshold homing methods. Its
dictionary is the EPOS4-style EDS in protocols/data or a DCF of a real EPOS4.
"""
