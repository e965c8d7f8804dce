"""Every public module, class and function of the runtime and the procedure framework says
what it does."""

import importlib
import inspect

import pytest

MODULES = ["bench.busspec", "bench.cli", "bench.clock", "bench.config", "bench.context",
           "bench.index", "bench.literal", "bench.nodes", "bench.operator", "bench.progress",
           "bench.record", "bench.recorder", "bench.registry", "bench.runfolder",
           "bench.session", "bench.single_drive", "bench.tomlwrite", "bench.trace",
           "procedures.base", "procedures.drive_check", "procedures.fits",
           "procedures.registry", "bench.cable_robot", "procedures.spring_calibration",
           "procedures.stiffness_modulation", "procedures.circle_tracking",
           *(f"procedures.cable.{name}" for name in (
               "rig", "guard", "monitor", "calibration", "parameters", "spring_fit",
               "perturbation", "tracking", "figures")),
           "bench.vsa_hd", "procedures.torque_deformation", "procedures.stiffness_settling",
           "procedures.vsa_datasheet",
           *(f"procedures.vsa.{name}" for name in (
               "actuator", "position_loop", "paths", "dynamics", "stiffness", "spring_fit",
               "setup", "deformation", "settling", "limits", "table_i", "report_deformation",
               "report_settling", "report_datasheet"))]


def public_members(module: object) -> list[tuple[str, object]]:
    members = []
    for name, value in vars(module).items():
        if name.startswith("_") or getattr(value, "__module__", None) != module.__name__:
            continue
        if inspect.isclass(value):
            members.append((name, value))
            members += [(f"{name}.{attr}", member) for attr, member in vars(value).items()
                        if not attr.startswith("_") and inspect.isfunction(member)]
        elif inspect.isfunction(value):
            members.append((name, value))
    return members


@pytest.mark.parametrize("name", MODULES)
def test_docstrings(name: str) -> None:
    module = importlib.import_module(name)
    assert inspect.getdoc(module), name
    missing = [member for member, value in public_members(module) if not inspect.getdoc(value)]
    assert not missing, f"{name}: no docstring on {missing}"
