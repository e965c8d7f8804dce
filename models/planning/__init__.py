"""Cable robot stiffness planning: pure numeric, on models.cable_robot.

objectives (eqs. 8-10), limits (eq. 7 constraints and margins), tension_line (fixed-base
equilibria in closed form), config_optimiser (eq. 7 at one pose), paths (the circle task),
trajectory (velocity-limited, raw and soft slider plans).
"""
