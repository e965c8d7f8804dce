"""Config merging, `--set` overrides and one-line validation errors naming key and value."""

from pathlib import Path

import pytest
from pydantic import Field

from bench.config import (
    ConfigError,
    StrictModel,
    apply_sets,
    bench_name,
    merge,
    user_document,
    validate,
)


class Plant(StrictModel):
    inertia_kg_m2: float = Field(1e-5, gt=0)


class Params(StrictModel):
    cycles: int = Field(3, ge=1)


class Drive(StrictModel):
    kind: str
    node_id: int = Field(ge=1, le=127)


BASE = {"bench": {"name": "single-drive"}, "nodes": {"motor1": {"kind": "epos", "node_id": 1}}}


def check(document: dict) -> object:
    return validate(document, plant_model=Plant, procedure_model=Params,
                    node_models={"epos": Drive})


def error_of(document: dict) -> str:
    with pytest.raises(ConfigError) as error:
        check(document)
    assert "\n" not in str(error.value)
    return str(error.value)


def test_defaults_fill_every_section() -> None:
    config = check(BASE)
    assert config.bench.cycle_period_s == 0.001 and config.bench.bitrate == 1_000_000
    assert config.plant.inertia_kg_m2 == 1e-5 and config.procedure.cycles == 3
    assert config.sim.seed == 0 and config.nodes["motor1"].node_id == 1
    assert "[nodes.motor1]" in config.to_toml()


def test_set_overrides_are_toml_literals() -> None:
    document = apply_sets(BASE, ["procedure.cycles=7", "plant.inertia_kg_m2=2e-5",
                                 "nodes.motor1.node_id=5", "bench.bus=virtual:x"])
    config = check(document)
    assert config.procedure.cycles == 7 and config.plant.inertia_kg_m2 == 2e-5
    assert config.nodes["motor1"].node_id == 5 and config.bench.bus == "virtual:x"


@pytest.mark.parametrize(("sets", "message"), [
    (["plant.fooo=1"], "unknown key 'plant.fooo'"),
    (["procedure.cycles=-3"], "'procedure.cycles' = -3: must be >= 1"),
    (["bench.cycle_period_s=0"], "'bench.cycle_period_s' = 0: must be >= 0.0001"),
    (["nodes.motor1.node_id=128"], "'nodes.motor1.node_id' = 128: must be <= 127"),
    (["nodes.motor1.kind=stepper"], "'nodes.motor1.kind' = 'stepper': unknown node kind"),
    (["procedure.cycles=many"], "'procedure.cycles' = 'many': input should be a valid integer"),
    (["nodes.motor2.node_id=2"], "missing key 'nodes.motor2.kind'"),
    (["sim.faults=[{ kind = 'heartbeat_stop' }]"],
     "fault heartbeat_stop needs a node_id (it is a node fault)"),
    (["sim.faults=[{ kind = 'gremlins', node_id = 1 }]"],
     "'sim.faults[0].kind' = 'gremlins': input should be 'silent', 'heartbeat_stop', "
     "'drive_fault',"),
    (["wat.x=1"], "unknown key 'wat'"),
])
def test_bad_values_name_key_and_value(sets: list[str], message: str) -> None:
    assert message in error_of(apply_sets(BASE, sets))


@pytest.mark.parametrize(("assignment", "message"), [
    ("procedure.cycles", "--set 'procedure.cycles': expected dotted.key=value"),
    ("procedure..x=1", "expected dotted.key=value"),
    ("bench.name.x=1", "'bench.name' is not a table"),
])
def test_bad_set_syntax(assignment: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        apply_sets(BASE, [assignment])


def test_user_file_merges_over_the_base(tmp_path: Path) -> None:
    path = tmp_path / "my.toml"
    path.write_text("[procedure]\ncycles = 4\n[bench]\ncycle_period_s = 0.002\n")
    user = user_document(path, ["procedure.cycles=5"])
    config = check(merge(BASE, user))
    assert config.procedure.cycles == 5 and config.bench.cycle_period_s == 0.002
    assert config.bench.name == "single-drive"
    assert bench_name(user, "single-drive") == "single-drive"
    assert bench_name({"bench": {"name": "vsa"}}, "single-drive") == "vsa"


def test_file_errors_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"config file '.*nope.toml' not found"):
        user_document(tmp_path / "nope.toml", [])
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant\n")
    with pytest.raises(ConfigError, match=r"config file '.*bad.toml': "):
        user_document(bad, [])
