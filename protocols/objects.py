"""Object-dictionary indices by name: one vocabulary for the master, the simulator and tests.

CiA 301 (communication profile), CiA 402 (drives), CiA 404 (measuring devices), CiA 406
(encoders) and the few maxon EPOS4 vendor objects the benches use. Sub-indices are given
where an object is a record or array and the benches use one entry of it, as
(index, sub-index) pairs; everything else is a plain index (sub-index 0).
"""

from __future__ import annotations

from typing import Final

# --- CiA 301 communication profile ---------------------------------------------------------
DEVICE_TYPE: Final = 0x1000
ERROR_REGISTER: Final = 0x1001
MANUFACTURER_STATUS: Final = 0x1002
PRE_DEFINED_ERROR_FIELD: Final = 0x1003
"""Error history: sub 0 the count, sub 1 the newest error."""
COB_ID_SYNC: Final = 0x1005
COMMUNICATION_CYCLE_PERIOD: Final = 0x1006
"""SYNC period (us); a real EPOS4 lacks it and uses INTERPOLATION_TIME_PERIOD."""
DEVICE_NAME: Final = 0x1008
STORE_PARAMETERS: Final = 0x1010
RESTORE_DEFAULT_PARAMETERS: Final = 0x1011
COB_ID_EMCY: Final = 0x1014
CONSUMER_HEARTBEAT_TIME: Final = 0x1016
"""Sub n: (producer node-ID << 16) | timeout in ms."""
PRODUCER_HEARTBEAT_TIME: Final = 0x1017
"""Heartbeat period (ms), 0 off."""
IDENTITY: Final = 0x1018
SDO_SERVER_PARAMETER: Final = 0x1200
RPDO_COMMUNICATION: Final = 0x1400
"""RPDO n's communication record is RPDO_COMMUNICATION + n - 1."""
RPDO_MAPPING: Final = 0x1600
TPDO_COMMUNICATION: Final = 0x1800
TPDO_MAPPING: Final = 0x1A00
COMMUNICATION_AREA: Final = (0x1000, 0x1FFF)
"""First and last index of the communication profile area (restored by NMT reset comm.)."""
WHOLE_DICTIONARY: Final = (0x0000, 0xFFFF)
"""First and last index of a whole dictionary (restored by NMT reset node and at power-on)."""

# --- CiA 402 drives and motion control ----------------------------------------------------
ERROR_CODE: Final = 0x603F
CONTROLWORD: Final = 0x6040
STATUSWORD: Final = 0x6041
QUICK_STOP_OPTION_CODE: Final = 0x605A
SHUTDOWN_OPTION_CODE: Final = 0x605B
DISABLE_OPERATION_OPTION_CODE: Final = 0x605C
FAULT_REACTION_OPTION_CODE: Final = 0x605E
ABORT_CONNECTION_OPTION_CODE: Final = 0x6007
"""What a drive does when its master is lost (heartbeat, node guarding): 0 nothing,
1 fault, 2 disable voltage, 3 quick stop."""
MODES_OF_OPERATION: Final = 0x6060
MODES_OF_OPERATION_DISPLAY: Final = 0x6061
POSITION_DEMAND_VALUE: Final = 0x6062
POSITION_ACTUAL_VALUE: Final = 0x6064
FOLLOWING_ERROR_WINDOW: Final = 0x6065
POSITION_WINDOW: Final = 0x6067
POSITION_WINDOW_TIME: Final = 0x6068
VELOCITY_ACTUAL_VALUE: Final = 0x606C
TARGET_TORQUE: Final = 0x6071
MAX_TORQUE: Final = 0x6072
MOTOR_RATED_TORQUE: Final = 0x6076
"""CiA 402 says mN m; the EPOS4 stores micro-N m (drivers.epos)."""
TORQUE_ACTUAL_VALUE: Final = 0x6077
TARGET_POSITION: Final = 0x607A
HOME_OFFSET: Final = 0x607C
SOFTWARE_POSITION_LIMIT: Final = 0x607D
"""Sub 1 minimum, sub 2 maximum (increments)."""
MAX_PROFILE_VELOCITY: Final = 0x607F
MAX_MOTOR_SPEED: Final = 0x6080
PROFILE_VELOCITY: Final = 0x6081
PROFILE_ACCELERATION: Final = 0x6083
PROFILE_DECELERATION: Final = 0x6084
QUICK_STOP_DECELERATION: Final = 0x6085
MOTION_PROFILE_TYPE: Final = 0x6086
HOMING_METHOD: Final = 0x6098
HOMING_SPEEDS: Final = 0x6099
"""Sub 1 speed during search for switch, sub 2 speed during search for zero."""
HOMING_ACCELERATION: Final = 0x609A
VELOCITY_OFFSET: Final = 0x60B1
TORQUE_OFFSET: Final = 0x60B2
INTERPOLATION_TIME_PERIOD: Final = 0x60C2
"""Sub 1 value, sub 2 power of ten: the cycle period is value * 10^index s."""
TARGET_VELOCITY: Final = 0x60FF
SUPPORTED_DRIVE_MODES: Final = 0x6502

# --- CiA 406 encoders --------------------------------------------------------------------
OPERATING_PARAMETERS: Final = 0x6000
"""Bit 0: code sequence (direction) reversed."""
MEASURING_UNITS_PER_REVOLUTION: Final = 0x6001
PRESET_VALUE: Final = 0x6003
POSITION_VALUE: Final = 0x6004

# --- CiA 404 measuring devices -----------------------------------------------------------
AI_PROCESS_VALUE: Final = (0x6130, 1)
"""Analogue input 1 process value (REAL32, or INTEGER32 with decimal digits)."""
AI_PHYSICAL_UNIT: Final = (0x6131, 1)
AI_DECIMAL_DIGITS: Final = (0x6132, 1)

# --- maxon EPOS4 vendor objects ----------------------------------------------------------
EPOS4_MOTOR_DATA: Final = 0x3001
EPOS4_NOMINAL_CURRENT: Final = (0x3001, 1)
"""mA."""
EPOS4_OUTPUT_CURRENT_LIMIT: Final = (0x3001, 2)
"""mA; the torque limit where a dictionary has no MAX_TORQUE."""
EPOS4_TORQUE_CONSTANT: Final = (0x3001, 5)
"""micro-N m per A."""
EPOS4_HOME_POSITION: Final = 0x30B0
EPOS4_HOME_OFFSET_MOVE_DISTANCE: Final = 0x30B1
EPOS4_CURRENT_THRESHOLD_HOMING: Final = 0x30B2
"""mA, for the current-threshold homing methods -1..-4."""
