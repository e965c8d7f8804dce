"""What a VSA-HD procedure does with a mismatch between the bench and its [dut] description:
check the gravity moment at the first sweep, and end a run whose actuator is not the described
one safely, as a FAIL that names the difference (procedures.vsa.dut_check)."""

from __future__ import annotations

import logging

import numpy as np

from procedures.base import Procedure, RunContext
from procedures.vsa.actuator import VsaActuator
from procedures.vsa.dut_check import DutMismatchError, gravity_moment
from procedures.vsa.setup import VsaSetup

log = logging.getLogger(__name__)


def check_gravity_moment(ctx: RunContext, setup: VsaSetup, trace: np.ndarray) -> None:
    """Fit the gravity moment to the first sweep's trace (test mass hung) and store it as
    fit `gravity_moment`; DutMismatchError when it is not the described one."""
    check = gravity_moment(trace, setup.nominal(), setup.link_load().load,
                           setup.analysis_filter(ctx.cycle_period_s))
    ctx.fit("gravity_moment", check)
    problem = check.mismatch(setup.params.gravity_moment_tolerance,
                             setup.dut.motor_to_link_ratio)
    if problem is not None:
        raise DutMismatchError(problem)


def end_on_mismatch(ctx: RunContext, procedure: Procedure, actuator: VsaActuator,
                    mismatch: DutMismatchError, pace_rad_s: float, min_s: float) -> None:
    """The actuator parked (preset 0, link hanging) if it can be without another mismatch,
    then disabled; every measurement not yet taken as not measured; the run failed with the
    mismatch as its reason."""
    try:
        actuator.park(pace_rad_s, min_s)
    except DutMismatchError as again:
        log.warning("parking after a mismatch stopped: %s", again)
    actuator.disable()
    for declared in procedure.measurements:
        ctx.not_measured(declared.name, "the actuator differs from its [dut] description")
    ctx.fail(str(mismatch))
