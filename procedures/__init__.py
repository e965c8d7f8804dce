"""Scripted characterisation procedures: typed parameters, declared measurements with units
and limits, steps through the drivers, analysis and fits, report sections. A procedure sees
the bench only through its RunContext (drivers by node name, the cycle clock, recorder,
prompts); it never imports the simulator. `registry` lists them by name; vsa/ and cable/ hold
what the procedures of each bench share."""
