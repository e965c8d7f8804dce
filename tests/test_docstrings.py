"""Every public module, class and function of the project says what it does."""

import importlib
import inspect
import pkgutil

import pytest

PACKAGES = ("protocols", "models", "drivers", "sim", "procedures", "bench")
MODULES = sorted(module.name for package in PACKAGES
                 for module in pkgutil.walk_packages(
                     importlib.import_module(package).__path__, f"{package}."))
"""Every module of every package of the project."""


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
