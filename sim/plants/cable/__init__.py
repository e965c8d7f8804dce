"""The elastic mobile cable robot plant: six ball-screw slider axes (`slider`), three elastic
cables to a caster-borne end-effector (`caster`, `friction`), a disturbance force, the in-line
cable force sensor, the simulated motion-capture tracker (`tracker_source`), its parameters
(`params`) and `plant.CablePlant`, which steps them together.
"""
