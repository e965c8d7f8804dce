"""The cable-robot bench seen from its procedures (master side, drivers only).

rig (the six slider axes, force sensor and tracker by node name; synchronised CSP moves and
plan following), guard (no command outside travel, step speed or spring extension limits
reaches the bus), monitor (slack cable, over-extension and tracker dropout from what the
drivers measure), calibration (the calibration file and the planner parameters it gives),
spring_fit, perturbation and tracking (analysis), figures (report plots).
"""
