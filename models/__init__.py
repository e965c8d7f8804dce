"""Pure numerical models shared by the simulated plants (true parameters) and by the
procedures and planners (nominal or calibrated parameters): spring elements, VSA-HD statics
and dynamics, cable-robot kinetostatics, fits with uncertainty, and the cable stiffness
planner. Plain functions on numpy arrays, SI units; no I/O and no import of the project's
other packages."""
