"""Slave-side CANopen (CiA 301) engine of one virtual node: the object dictionary store with
access rights and write hooks, the SDO server, the PDO engine (SYNC and event TPDOs, RPDOs,
remapping), the EMCY producer, and `slave.SlaveNode`, which ties them to NMT and heartbeat.
Devices build on a SlaveNode; nothing here knows a device profile.
"""
