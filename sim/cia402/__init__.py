"""A vendor-neutral simulated CiA 402 servo drive: `drive.VirtualCia402Drive` (power state
machine, quick stop, faults, actual values) with its modes of operation (CST, CSV, CSP, PVM,
PPM in `modes`, HMM with the standard current-position methods in `homing`), the trapezoidal
profiles and velocity ramps they follow and the cascaded servo loops that turn demands into
motor torque. Modes reach their drive only through the `drive_host.DriveHost` protocol, so a
vendor's drive (sim.epos) changes the drive, not the modes. Its dictionary is the plain
CiA 402 servo drive EDS in protocols/data.
"""
