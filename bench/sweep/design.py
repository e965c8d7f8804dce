"""The design of a sweep: which runs of one procedure it is made of.

A sweep is the product of a grid over config keys (`--grid KEY=V1,V2,...`, values TOML
literals), random samples of other keys (`--sample KEY=uniform(a,b)`, `--samples N`, drawn
from `design_seed`) and seeds (`--seeds N`: sim.seed 0 .. N-1). Each point is an independent
lock-step run with its own `--set`s and seed; its key names it for good, so a sweep run
again finds the points it already has. A sweep TOML holds the same:

    procedure = "spring-calibration"
    sets = ["procedure.steps=5"]          # applied to every point
    seeds = 40
    samples = 8
    design_seed = 0
    [grid]
    "plant.tracker.noise_std_m" = [0.0002, 0.001]
    [sample]
    "plant.force_sensor.noise_std_n" = "uniform(0.005, 0.02)"
"""

from __future__ import annotations

import hashlib
import itertools
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bench.config import ConfigError, read_toml
from bench.tomlwrite import literal

_DISTRIBUTION = re.compile(
    r"^\s*(uniform|loguniform|normal)\(\s*([^,()]+?)\s*,\s*([^,()]+?)\s*\)\s*$")


@dataclass(frozen=True)
class Distribution:
    """A random parameter: uniform(low, high), loguniform(low, high) or normal(mean, std)."""

    kind: str
    a: float
    b: float

    def draw(self, rng: np.random.Generator) -> float:
        """One value."""
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        if self.kind == "loguniform":
            return float(np.exp(rng.uniform(np.log(self.a), np.log(self.b))))
        return float(rng.normal(self.a, self.b))


def parse_distribution(key: str, text: str) -> Distribution:
    """`uniform(a,b)`, `loguniform(a,b)` or `normal(mean,std)`; ConfigError naming `key`."""
    match = _DISTRIBUTION.match(text)
    if match is None:
        raise ConfigError(f"--sample {key}={text!r}: expected uniform(a,b), loguniform(a,b) "
                          "or normal(mean,std)")
    kind, a_text, b_text = match.groups()
    try:
        a, b = float(a_text), float(b_text)
    except ValueError:
        raise ConfigError(f"--sample {key}={text!r}: bounds must be numbers") from None
    if not (np.isfinite(a) and np.isfinite(b)):
        raise ConfigError(f"--sample {key}={text!r}: bounds must be finite")
    if kind == "normal" and b <= 0:
        raise ConfigError(f"--sample {key}={text!r}: the standard deviation must be > 0")
    if kind != "normal" and not a < b:
        raise ConfigError(f"--sample {key}={text!r}: need low < high")
    if kind == "loguniform" and a <= 0:
        raise ConfigError(f"--sample {key}={text!r}: loguniform needs low > 0")
    return Distribution(kind, a, b)


def parse_grid(assignment: str) -> tuple[str, tuple[object, ...]]:
    """`KEY=V1,V2,...` -> (key, values); the values are TOML literals (arrays allowed)."""
    key, eq, text = assignment.partition("=")
    if not eq or not key.strip() or not text.strip():
        raise ConfigError(f"--grid {assignment!r}: expected KEY=V1,V2,...")
    try:
        values = tomllib.loads(f"v = [{text}]")["v"]
    except tomllib.TOMLDecodeError:
        raise ConfigError(f"--grid {assignment!r}: the values are not TOML literals "
                          "(strings need quotes)") from None
    if not values:
        raise ConfigError(f"--grid {assignment!r}: no values")
    return key.strip(), tuple(values)


@dataclass(frozen=True)
class Point:
    """One run of the sweep: the procedure's `--set`s of this point and its seed."""

    sets: tuple[str, ...]
    seed: int
    parameters: Mapping[str, object]
    """The swept values of this point, by config key."""

    @property
    def key(self) -> str:
        """A name of the point that does not change between runs of the sweep."""
        text = "\n".join((*self.sets, f"seed={self.seed}"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class SweepDesign:
    """A procedure, the `--set`s every point shares and how the points vary."""

    procedure: str
    sets: tuple[str, ...] = ()
    grid: Mapping[str, tuple[object, ...]] = field(default_factory=dict)
    sample: Mapping[str, Distribution] = field(default_factory=dict)
    samples: int = 1
    seeds: int = 1
    design_seed: int = 0

    def __post_init__(self) -> None:
        if self.seeds < 1 or self.samples < 1:
            raise ConfigError(f"a sweep needs seeds >= 1 and samples >= 1, got "
                              f"{self.seeds} and {self.samples}")
        clash = set(self.grid) & set(self.sample)
        if clash:
            raise ConfigError(f"{', '.join(sorted(clash))}: both gridded and sampled")

    def points(self) -> list[Point]:
        """Every point: grid x samples x seeds, in that order (seeds vary fastest)."""
        rng = np.random.default_rng(self.design_seed)
        draws = [{key: dist.draw(rng) for key, dist in self.sample.items()}
                 for _ in range(self.samples if self.sample else 1)]
        keys = list(self.grid)
        points = []
        for combination in itertools.product(*(self.grid[k] for k in keys)):
            for drawn in draws:
                parameters = {**dict(zip(keys, combination, strict=True)), **drawn}
                sets = (*self.sets, *(f"{k}={literal(v)}" for k, v in parameters.items()))
                points += [Point(sets, seed, parameters) for seed in range(self.seeds)]
        return points


def design_from_options(procedure: str, *, sets: Sequence[str], grid: Sequence[str],
                        sample: Sequence[str], samples: int, seeds: int,
                        design_seed: int) -> SweepDesign:
    """The design `bench sweep` options describe."""
    grids = dict(parse_grid(g) for g in grid)
    samples_by_key = {}
    for assignment in sample:
        key, eq, text = assignment.partition("=")
        if not eq:
            raise ConfigError(f"--sample {assignment!r}: expected KEY=uniform(a,b)")
        samples_by_key[key.strip()] = parse_distribution(key.strip(), text)
    return SweepDesign(procedure, tuple(sets), grids, samples_by_key, samples, seeds,
                       design_seed)


_FILE_KEYS = {"procedure", "sets", "grid", "sample", "samples", "seeds", "design_seed"}


def design_from_file(path: Path) -> SweepDesign:
    """The design a sweep TOML describes (see the module docstring)."""
    document = read_toml(path)
    unknown = set(document) - _FILE_KEYS
    if unknown:
        raise ConfigError(f"sweep file '{path}': unknown key '{sorted(unknown)[0]}' "
                          f"(keys: {', '.join(sorted(_FILE_KEYS))})")
    if not isinstance(document.get("procedure"), str):
        raise ConfigError(f"sweep file '{path}': 'procedure' must name a procedure")
    grid = document.get("grid", {})
    sample = document.get("sample", {})
    if not all(isinstance(v, list) and v for v in grid.values()):
        raise ConfigError(f"sweep file '{path}': every [grid] key needs a non-empty list")
    return SweepDesign(
        document["procedure"], tuple(document.get("sets", ())),
        {k: tuple(v) for k, v in grid.items()},
        {k: parse_distribution(k, str(v)) for k, v in sample.items()},
        int(document.get("samples", 1)), int(document.get("seeds", 1)),
        int(document.get("design_seed", 0)))


def with_options(design: SweepDesign, *, sets: Sequence[str], grid: Sequence[str],
                 sample: Sequence[str], samples: int | None, seeds: int | None,
                 design_seed: int | None) -> SweepDesign:
    """A sweep file's design with command-line options over it: `--set`s after the file's,
    `--grid`/`--sample` keys added (or replacing the file's), counts replaced when given."""
    extra = design_from_options(design.procedure, sets=sets, grid=grid, sample=sample,
                                samples=1, seeds=1, design_seed=0)
    grids = {k: v for k, v in design.grid.items() if k not in extra.sample}
    draws = {k: v for k, v in design.sample.items() if k not in extra.grid}
    return SweepDesign(
        design.procedure, (*design.sets, *extra.sets), {**grids, **extra.grid},
        {**draws, **extra.sample}, design.samples if samples is None else samples,
        design.seeds if seeds is None else seeds,
        design.design_seed if design_seed is None else design_seed)
