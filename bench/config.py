"""Run configuration: TOML files, `--set dotted.key=value` overrides, pydantic validation.

A run's document has the sections [bench], [nodes.NAME], [dut], [plant], [procedure], [sim],
[run] (who and what: DUT serial, operator, station) and [limits] (bench.limits). The shipped
default of the bench (bench/configs/NAME.toml) is the base; a user's config file is merged over
it, then every `--set` in order. [dut] (the device under test as its description gives it:
what procedures may assume) is validated by the bench's DUT model, and it fills the defaults
of [plant] (the simulated hardware), which the bench's plant model validates; a key given in
[plant] makes the simulated plant differ from the description. [procedure] is validated by
the procedure's parameter model, each [nodes.NAME] by the model of its `kind`.
Every error is one line naming the key and the value.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Self, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from bench.busspec import DEFAULT_BITRATE
from bench.literal import parse_literal
from bench.tomlwrite import dumps
from protocols.emcy import GENERIC_ERROR
from protocols.errors import BadInputError
from sim.faults import FaultInjection, FaultKind

Model = TypeVar("Model", bound=BaseModel)

SECTIONS = ("bench", "nodes", "dut", "plant", "procedure", "sim", "run", "limits")


class ConfigError(BadInputError):
    """A config file, `--set` or value that cannot make a valid run configuration."""


class StrictModel(BaseModel):
    """Base of every config section: unknown keys are errors, numbers are finite (no inf or
    nan unless a field says so), values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class NodeSection(StrictModel):
    """What every [nodes.NAME] has, whatever its kind (bench.node_kinds has the kinds)."""

    kind: str
    node_id: int = Field(ge=1, le=127)


class BenchSection(StrictModel):
    """[bench]: which bench and how its bus and cycle run."""

    name: str
    cycle_period_s: float = Field(0.001, ge=0.0001, le=0.1)
    bitrate: int = Field(DEFAULT_BITRATE, ge=10_000, le=1_000_000)
    """Nominal CAN bitrate (bit/s), python-can's term."""
    substeps: int = Field(10, ge=1, le=1000)
    """Plant integration steps per cycle in the simulated bench."""
    bus: str | None = None
    """Bus spec (see bench.busspec); None runs the simulated bench in-process."""
    prompt_timeout_s: float = Field(600.0, gt=0.0, le=86400.0)
    """Longest wait for a person's answer to an operator prompt before the run aborts (s)."""
    master_node_id: int = Field(127, ge=1, le=127)
    """The master's own node-ID: it produces its heartbeat on 0x700 + it."""
    master_heartbeat_period_s: float = Field(0.05, gt=0.0, le=1.0)
    """Period of the master's heartbeat (s, bench time: lock-step runs stay repeatable)."""
    master_heartbeat_timeout_s: float = Field(0.15, gt=0.0, le=10.0)
    """Silence after which every drive's heartbeat consumer (0x1016) takes the master for
    lost and stops by itself (0x6007 quick stop, then 0x605A disable)."""

    @model_validator(mode="after")
    def _master_heartbeat_timeout_covers_its_period(self) -> Self:
        if self.master_heartbeat_timeout_s <= self.master_heartbeat_period_s:
            raise ValueError(f"master_heartbeat_timeout_s {self.master_heartbeat_timeout_s} s "
                             f"must exceed master_heartbeat_period_s "
                             f"{self.master_heartbeat_period_s} s")
        return self


class FaultConfig(StrictModel):
    """One fault the simulated bench injects (sim.faults.FaultInjection has what each field
    means), for tests of the abort paths and the fault campaign."""

    kind: FaultKind
    node_id: int | None = Field(None, ge=1, le=127)
    """The node of a node fault; none for a bench fault (signal, plant)."""
    at_s: float = Field(0.0, ge=0.0)
    """Time (s) of the devices' time base at which the fault starts."""
    emcy_code: int = Field(GENERIC_ERROR, ge=0, le=0xFFFF)
    """EMCY code of a drive_fault (0: the drive faults without EMCY)."""
    rate: float = Field(1.0, gt=0.0, le=1.0)
    seed: int = Field(0, ge=0)
    signal: str = "SIGINT"
    count: int = Field(1, ge=1, le=1000)
    cob_id: int | None = Field(None, ge=0, le=0x7FF)
    plant_fault: str = ""

    @model_validator(mode="after")
    def _a_fault_the_simulation_knows(self) -> Self:
        self.injection()  # ValueError names what does not fit
        return self

    def injection(self) -> FaultInjection:
        """The fault as the simulated bench takes it."""
        return FaultInjection(**self.model_dump())


class SimSection(StrictModel):
    """[sim]: the simulated plant's seed and injected faults."""

    seed: int = Field(0, ge=0, le=2**63 - 1)
    """Seed of the simulated plant's random streams (a 64-bit signed integer, as stored)."""
    faults: tuple[FaultConfig, ...] = ()


class NoDeviceDescription(StrictModel):
    """[dut] of a bench whose device under test has nothing the procedures assume (no keys)."""


PlantDefaults = Callable[[Any], Mapping[str, Any]]
"""The [plant] defaults a bench derives from its validated [dut] (a document, not validated)."""


class RunSection(StrictModel):
    """[run]: what the run is about, recorded in results.json, the report and the index."""

    dut: str = ""
    """Serial number (or name) of the device under test; `--dut` sets it."""
    operator: str = ""
    """Who ran it; `--operator` sets it."""
    station: str = ""
    """Which bench or lab station it ran on."""
    sweep: str = ""
    """The sweep the run is a point of (`bench sweep` sets it); "" for a run of its own."""


class OpenSection(BaseModel):
    """A section nobody validates in this context (e.g. [procedure] under `bench sim`)."""

    model_config = ConfigDict(extra="allow", frozen=True)


@dataclass(frozen=True)
class RunConfig:
    """A validated run configuration."""

    bench: BenchSection
    nodes: Mapping[str, NodeSection]
    plant: BaseModel
    procedure: BaseModel
    sim: SimSection
    dut: BaseModel = field(default_factory=NoDeviceDescription)
    """The device under test as described ([dut]): what procedures may assume."""
    run: RunSection = field(default_factory=RunSection)
    limits: Mapping[str, Any] = field(default_factory=dict)
    """The [limits] table as written; bench.limits validates it against the procedure."""

    def to_document(self) -> dict[str, Any]:
        """The effective configuration as a plain TOML-ready dict (defaults filled in)."""
        def dump(model: BaseModel) -> dict[str, Any]:
            return model.model_dump(mode="json", exclude_none=True)
        return {"bench": dump(self.bench),
                "nodes": {name: dump(node) for name, node in self.nodes.items()},
                "dut": dump(self.dut), "plant": dump(self.plant), "procedure": dump(self.procedure),
                "sim": dump(self.sim), "run": dump(self.run), "limits": dict(self.limits)}

    def to_toml(self) -> str:
        """The effective configuration as TOML text."""
        return dumps(self.to_document())


def read_toml(path: Path) -> dict[str, Any]:
    """Parse the TOML file `path`; errors name the file."""
    try:
        with path.open("rb") as file:
            return tomllib.load(file)
    except FileNotFoundError:
        raise ConfigError(f"config file '{path}' not found") from None
    except IsADirectoryError:
        raise ConfigError(f"config file '{path}' is a folder, not a TOML file") from None
    except UnicodeDecodeError:
        raise ConfigError(f"config file '{path}' is not UTF-8 text (a binary file?)") from None
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise ConfigError(f"config file '{path}': {error}") from None


def merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """`over` merged into a copy of `base`, table by table; `over` wins on a value."""
    merged = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def apply_set(document: Mapping[str, Any], assignment: str) -> dict[str, Any]:
    """`document` with one `dotted.key=value` override; the value is a TOML literal."""
    key, eq, text = assignment.partition("=")
    parts = key.strip().split(".")
    if not eq or not all(parts):
        raise ConfigError(f"--set {assignment!r}: expected dotted.key=value")
    try:
        nested: object = parse_literal(text.strip())
    except ValueError as error:
        raise ConfigError(f"--set {key.strip()}: {error}") from None
    for part in reversed(parts):
        nested = {part: nested}
    probe: object = document
    for depth, part in enumerate(parts[:-1]):
        probe = probe.get(part, {}) if isinstance(probe, Mapping) else None
        if not isinstance(probe, Mapping):
            raise ConfigError(f"--set {assignment!r}: '{'.'.join(parts[:depth + 1])}' "
                              "is not a table")
    return merge(document, nested)  # type: ignore[arg-type]


def apply_sets(document: Mapping[str, Any], assignments: Iterable[str]) -> dict[str, Any]:
    """`document` with every override applied in order."""
    result = dict(document)
    for assignment in assignments:
        result = apply_set(result, assignment)
    return result


_BOUND_WORDS = {"greater_than_equal": (">=", "ge"), "greater_than": (">", "gt"),
                "less_than_equal": ("<=", "le"), "less_than": ("<", "lt")}


def _describe(error: Mapping[str, Any], prefix: str) -> str:
    """One pydantic error as `'key' = value: problem`."""
    key = prefix
    for part in error["loc"]:
        key += f"[{part}]" if isinstance(part, int) else f".{part}"
    key = key.strip(".")
    kind = error["type"]
    if kind == "extra_forbidden":
        return f"unknown key '{key}'"
    if kind == "missing":
        return f"missing key '{key}'"
    if kind in _BOUND_WORDS:
        word, ctx_key = _BOUND_WORDS[kind]
        problem = f"must be {word} {error['ctx'][ctx_key]}"
    else:
        message = error["msg"].removeprefix("Value error, ")
        problem = message[0].lower() + message[1:]
    if not error["loc"] and isinstance(error["input"], Mapping):  # a check across the keys
        return f"'{key}': {problem}"
    return f"'{key}' = {error['input']!r}: {problem}"


def validate_section(model: type[Model], data: object, prefix: str) -> Model:
    """`data` validated by `model`; the first error becomes a one-line ConfigError."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"'{prefix}' = {data!r}: must be a table")
    try:
        return model.model_validate(data)
    except ValidationError as error:
        problems = error.errors()
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise ConfigError(_describe(problems[0], prefix) + more) from None


def validate(document: Mapping[str, Any], *, plant_model: type[BaseModel],
             procedure_model: type[BaseModel],
             node_models: Mapping[str, type[NodeSection]],
             dut_model: type[BaseModel] = NoDeviceDescription,
             plant_defaults: PlantDefaults | None = None) -> RunConfig:
    """Validate a merged document into a RunConfig; [plant] over the defaults that
    `plant_defaults` derives from the validated [dut]."""
    for key in document:
        if key not in SECTIONS:
            raise ConfigError(f"unknown key '{key}' (sections: {', '.join(SECTIONS)})")
    dut = validate_section(dut_model, document.get("dut", {}), "dut")
    plant = document.get("plant", {})
    if plant_defaults is not None and isinstance(plant, Mapping):
        plant = merge(plant_defaults(dut), plant)
    config = RunConfig(
        bench=validate_section(BenchSection, document.get("bench", {}), "bench"),
        nodes=validate_nodes(document.get("nodes", {}), node_models),
        plant=validate_section(plant_model, plant, "plant"),
        procedure=validate_section(procedure_model, document.get("procedure", {}), "procedure"),
        sim=validate_section(SimSection, document.get("sim", {}), "sim"),
        dut=dut,
        run=validate_section(RunSection, document.get("run", {}), "run"),
        limits=_limits_table(document.get("limits", {})),
    )
    _check_faults_name_nodes(config)
    _check_master_node_id(config)
    return config


def _check_master_node_id(config: RunConfig) -> None:
    """No node of the bench has the master's node-ID (its heartbeat COB-ID is the master's)."""
    for name, node in config.nodes.items():
        if node.node_id == config.bench.master_node_id:
            raise ConfigError(f"'nodes.{name}.node_id' = {node.node_id}: the master's own "
                              f"node-ID (bench.master_node_id)")


def _limits_table(limits: object) -> Mapping[str, Any]:
    """[limits] as a table (its keys are checked against the procedure by bench.limits)."""
    if not isinstance(limits, Mapping):
        raise ConfigError(f"'limits' = {limits!r}: must be a table")
    return dict(limits)


def _check_faults_name_nodes(config: RunConfig) -> None:
    """Every injected fault names a node of the bench."""
    ids = {node.node_id: name for name, node in config.nodes.items()}
    for i, fault in enumerate(config.sim.faults):
        if fault.node_id is not None and fault.node_id not in ids:
            known = ", ".join(f"{nid} ({name})" for nid, name in sorted(ids.items()))
            raise ConfigError(f"'sim.faults[{i}].node_id' = {fault.node_id}: no node of the "
                              f"bench has this node-ID (nodes: {known})")


def validate_nodes(nodes: object, node_models: Mapping[str, type[NodeSection]]
                   ) -> dict[str, NodeSection]:
    """Every [nodes.NAME] table validated by the model of its kind."""
    if not isinstance(nodes, Mapping):
        raise ConfigError(f"'nodes' = {nodes!r}: must be a table of [nodes.NAME] tables")
    validated = {name: _validate_node(name, node, node_models) for name, node in nodes.items()}
    seen: dict[int, str] = {}
    for name, node in validated.items():
        node_id = node.node_id
        if node_id in seen:
            raise ConfigError(f"'nodes.{name}.node_id' = {node_id}: node '{seen[node_id]}' "
                              "has the same node-ID")
        seen[node_id] = name
    return validated


def _validate_node(name: str, node: object, node_models: Mapping[str, type[NodeSection]]
                   ) -> NodeSection:
    """[nodes.NAME] validated by the model its `kind` names."""
    prefix = f"nodes.{name}"
    if not isinstance(node, Mapping):
        raise ConfigError(f"'{prefix}' = {node!r}: must be a table")
    kind = node.get("kind")
    if not isinstance(kind, str) or kind not in node_models:
        kinds = ", ".join(node_models)
        if kind is None:
            raise ConfigError(f"missing key '{prefix}.kind' (one of {kinds})")
        raise ConfigError(f"'{prefix}.kind' = {kind!r}: unknown node kind (one of {kinds})")
    return validate_section(node_models[kind], node, prefix)


def user_document(config_file: Path | None, sets: Sequence[str]) -> dict[str, Any]:
    """The user's config file (if any) with every `--set` applied, not yet merged."""
    document = read_toml(config_file) if config_file is not None else {}
    return apply_sets(document, sets)


def bench_name(document: Mapping[str, Any], default: str) -> str:
    """The bench a user document asks for, else `default` (the procedure's bench)."""
    section = document.get("bench", {})
    name = section.get("name", default) if isinstance(section, Mapping) else default
    if not isinstance(name, str):
        raise ConfigError(f"'bench.name' = {name!r}: must be a string")
    return name
