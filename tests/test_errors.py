"""One error root: every error the runtime, drivers and procedures raise on purpose derives
from protocols.errors.StiffBenchError, whose exit code the `bench` command returns, so no
module keeps a hand-written list of error classes."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

from protocols.errors import BadInputError, RunAbortedError, StiffBenchError

ROOT = Path(__file__).resolve().parents[1]
RAISING_PACKAGES = ("bench", "drivers", "procedures")
"""Layers whose errors reach the user; models and protocols' codec errors are caught and
named by the layers above (models may import nothing of the project)."""


def _modules(package: str) -> list[str]:
    return sorted(m.name for m in pkgutil.walk_packages(
        importlib.import_module(package).__path__, f"{package}."))


def _error_classes() -> list[type[BaseException]]:
    classes = []
    for package in RAISING_PACKAGES:
        for name in _modules(package):
            module = importlib.import_module(name)
            classes += [value for value in vars(module).values()
                        if inspect.isclass(value) and issubclass(value, Exception)
                        and value.__module__ == name]
    return classes


@pytest.mark.parametrize("error", _error_classes(), ids=lambda c: f"{c.__module__}.{c.__name__}")
def test_every_error_of_the_runtime_drivers_and_procedures_has_the_root(
        error: type[BaseException]) -> None:
    assert issubclass(error, BadInputError | RunAbortedError), error


def test_no_hand_kept_lists_of_error_classes() -> None:
    """`BAD_INPUT = (ConfigError, BusSpecError, ...)` or `except (ConfigError, ...)` tuples of
    the project's own errors are gone from the runtime: the root says it."""
    ours = {error.__name__ for error in _error_classes()}
    tuples = re.compile(r"(?:=|except)\s*\(([\w., ]+)\)")
    offenders = []
    for path in (ROOT / "bench").rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        if re.search(r"\b(BAD_INPUT|ABORTS)\s*=", text):
            offenders.append(str(path.relative_to(ROOT)))
        for names in tuples.findall(text):
            if len({n.strip().rsplit(".", 1)[-1] for n in names.split(",")} & ours) >= 2:
                offenders.append(f"{path.relative_to(ROOT)}: ({names})")
    assert not offenders


def test_exit_codes_are_those_the_readme_promises() -> None:
    assert StiffBenchError.exit_code == 3
    assert BadInputError.exit_code == 2 and RunAbortedError.exit_code == 3
