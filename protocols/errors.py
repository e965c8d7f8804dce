"""The root of every error StiffBench raises on purpose, and the exit code each maps to.

Every layer raises these (protocols, drivers, sim, procedures, bench), so the root lives in
the bottom layer. The `bench` command turns an error that escapes into its `exit_code` with
its one-line message; anything else that escapes is a bug ("internal error").
"""

from __future__ import annotations

from typing import ClassVar

EXIT_PASS = 0
EXIT_FAIL = 1
EXIT_BAD_INPUT = 2
EXIT_ABORTED = 3


class StiffBenchError(Exception):
    """Root of the project's errors; the message is one line that names the problem."""

    exit_code: ClassVar[int] = EXIT_ABORTED


class BadInputError(StiffBenchError):
    """Input the user can correct (config key or value, procedure, bench, bus spec, file):
    refused before a run starts, exit code 2."""

    exit_code = EXIT_BAD_INPUT


class RunAbortedError(StiffBenchError):
    """The run could not go on (device fault, lost node, bus, operator, plant limit): the run
    folder says ABORTED with this reason, exit code 3."""

    exit_code = EXIT_ABORTED
