"""Master side of the bench: one driver per device kind over a single-threaded CAN network.

network      MasterNetwork: frame pump (idle hook for in-process sims), SYNC, NMT, heartbeats
sdo_client   blocking SDO client, typed by the node's object dictionary
pdo_config   PDO remapping over SDO in pre-operational
node         CanopenNode: readiness, communication set-up, EMCY faults
epos         EposDrive: CiA 402 drive (CST/CSP/CSV cyclic, PPM moves, homing) in SI
slider       SliderAxis: an EposDrive in mm with travel limits
sensor       SyncSensor: one process value in TPDO1 on SYNC
encoder      Encoder (CiA 406); force_sensor: ForceSensor (CiA 404); tracker: Tracker interface
registry     device kind names -> driver classes
errors       the typed errors
"""
