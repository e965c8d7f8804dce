"""Wire formats and device profiles, pure functions with no I/O: CANopen services (NMT, SYNC,
EMCY, heartbeat, SDO, PDO), CiA 402 states and modes, object indices by name (CiA 301/402/
404/406 and the EPOS4 objects used), data types, device units, bus load, object dictionaries
from EDS/DCF files (the shipped EDS files live in data/), and the project's error root. The
bottom layer: it imports nothing else of the project."""
