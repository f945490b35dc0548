"""Campaign specs: a base scenario, runs and seed, dispersions, sweeps, replay and keep policy.

A spec is a small TOML document (or a built-in name, see ``builtins.py``)::

    name = "stability-margin"
    base = "paper-fig8-9"          # built-in scenario or scenario file (relative to the spec)
    runs = 20                      # runs per sweep point
    seed = 1
    replay = true                  # replay each run's recording with the ground tool
    keep = "summary"               # summary | failed | all: what stays on disk per run
    [set]                          # base-scenario overrides, as on the command line
    "duration_s" = 120.0
    [sweep]                        # a grid over scenario keys (their product)
    "dissipation.power_w" = [1.5, 2.0, 2.5]
    [dispersions]                  # per scenario key, drawn per run (element-wise for lists)
    "actuators.axial_thrust_error" = { dist = "uniform", lo = -0.1, hi = 0.1 }
    "sensors.acc_misalignment_mrad" = { dist = "normal", mean = 12.0, sd = 1.0, lo = 9, hi = 15 }
    "sun.elevation_deg" = { dist = "choice", values = [0.0, 20.0] }

Run ``i`` takes sweep point ``i % points`` and draws its dispersions from the ``i``-th child of
``numpy.random.SeedSequence(seed)`` (so a run depends only on the spec and its index).
"""

from __future__ import annotations

import copy
import itertools
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from ..errors import ScenarioError, UsageError
from ..scenario import BUILTINS as SCENARIO_BUILTINS
from ..scenario import SCHEMA, load_scenario
from ..scenario_schema import Key
from .builtins import BUILTIN_SPECS

MAX_RUNS_WITHOUT_YES = 5000
"""Above this many runs a campaign needs --yes (about an hour of a 100-worker cluster)."""

KEEP = ("summary", "failed", "all")
DISTRIBUTIONS = {"uniform": ("lo", "hi"), "normal": ("mean", "sd", "lo", "hi"),
                 "choice": ("values",)}
SPEC_KEYS = ("name", "description", "base", "runs", "seed", "replay", "keep", "set", "sweep",
             "dispersions")


@dataclass(frozen=True)
class Dispersion:
    """One dispersed scenario key: ``uniform(lo, hi)``, ``normal(mean, sd)`` clipped to
    [lo, hi], or ``choice(values)``; lists are drawn element by element."""

    key: str
    dist: str
    params: tuple[tuple[str, Any], ...]
    length: int | None

    def draw(self, rng: np.random.Generator) -> Any:
        p = dict(self.params)
        size = self.length or 1
        if self.dist == "uniform":
            v = rng.uniform(p["lo"], p["hi"], size)
        elif self.dist == "normal":
            v = np.clip(rng.normal(p["mean"], p["sd"], size), p["lo"], p["hi"])
        else:
            picks = rng.integers(0, len(p["values"]), size)
            out = [p["values"][int(j)] for j in picks]
            return out if self.length else out[0]
        values = [float(x) for x in v]
        return values if self.length else values[0]


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign. ``source`` is what the user named (built-in or file), ``cli_sets``
    the --set items given on the command line (kept for the rerun command)."""

    name: str
    description: str
    source: str
    base: str
    runs: int
    seed: int
    replay: bool
    keep: str
    sets: tuple[str, ...]
    sweep: tuple[tuple[str, tuple[Any, ...]], ...]
    dispersions: tuple[Dispersion, ...]
    cli_sets: tuple[str, ...] = ()
    toml: str = ""

    @property
    def points(self) -> list[dict[str, Any]]:
        """The sweep grid, one dict of key -> value per point (one empty point without sweep)."""
        keys = [k for k, _ in self.sweep]
        return [dict(zip(keys, combo, strict=True))
                for combo in itertools.product(*(v for _, v in self.sweep))]

    @property
    def total_runs(self) -> int:
        return self.runs * len(self.points)

    def value_columns(self) -> list[str]:
        """Names of the swept and dispersed columns of runs.parquet, in spec order."""
        cols = [k for k, _ in self.sweep]
        for d in self.dispersions:
            cols += [f"{d.key}[{j}]" for j in range(d.length)] if d.length else [d.key]
        return cols


@dataclass(frozen=True)
class RunPlan:
    """What run ``index`` is: its scenario seed, its swept and dispersed values and the
    ``--set`` overrides that make its scenario from the base."""

    index: int
    seed: int
    values: dict[str, Any]
    overrides: tuple[str, ...]

    def scenario(self, spec: CampaignSpec):
        """The run's resolved ``Scenario``."""
        return load_scenario(spec.base, self.overrides, seed=self.seed)


def toml_literal(value: Any) -> str:
    """``value`` as a TOML literal for ``--set`` (floats round-trip exactly)."""
    return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()


def plan(spec: CampaignSpec, index: int) -> RunPlan:
    """Run ``index``: sweep point ``index % points``, dispersions from SeedSequence child
    ``index`` of the spec seed, and the scenario seed from the same child."""
    points = spec.points
    point = points[index % len(points)]
    draws, scenario_seq = np.random.SeedSequence(spec.seed, spawn_key=(index,)).spawn(2)
    rng = np.random.default_rng(draws)
    values: dict[str, Any] = dict(point)
    columns: dict[str, Any] = dict(point)
    for d in spec.dispersions:
        v = d.draw(rng)
        values[d.key] = v
        if d.length:
            columns.update({f"{d.key}[{j}]": x for j, x in enumerate(v)})
        else:
            columns[d.key] = v
    seed = int(scenario_seq.generate_state(1, np.uint64)[0] >> np.uint64(1))
    overrides = spec.sets + tuple(f"{k}={toml_literal(v)}" for k, v in values.items())
    return RunPlan(index, seed, columns, overrides)


# --- loading and checking ------------------------------------------------------------------------


def _scenario_key(path: str, where: str) -> Key:
    node: Any = SCHEMA
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            raise UsageError(f"campaign key '{where}': unknown scenario key '{path}'")
        node = node[part]
    if not isinstance(node, Key):
        raise UsageError(f"campaign key '{where}': '{path}' is a table, not a scenario key")
    return node


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise UsageError(f"campaign key '{where}' must be a finite number, got {value!r}")
    return float(value)


def _dispersion(key: str, given: Any) -> Dispersion:
    where = f"dispersions.{key}"
    schema_key = _scenario_key(key, where)
    if not isinstance(given, Mapping) or "dist" not in given:
        raise UsageError(f"campaign key '{where}' must be a table with a 'dist'")
    dist = given["dist"]
    if dist not in DISTRIBUTIONS:
        raise UsageError(f"campaign key '{where}.dist' = {dist!r} is not one of "
                         f"{', '.join(DISTRIBUTIONS)}")
    need = DISTRIBUTIONS[dist]
    extra = [k for k in given if k != "dist" and k not in need]
    if extra:
        raise UsageError(f"unknown campaign key '{where}.{extra[0]}' for dist = {dist!r}")
    missing = [k for k in need if k not in given]
    if missing:
        raise UsageError(f"campaign key '{where}.{missing[0]}' is missing (dist = {dist!r})")
    if dist == "choice":
        values = given["values"]
        if not isinstance(values, list) or not values:
            raise UsageError(f"campaign key '{where}.values' must be a non-empty list")
        params: tuple[tuple[str, Any], ...] = (("values", tuple(values)),)
    else:
        params = tuple((k, _number(given[k], f"{where}.{k}")) for k in need)
        p = dict(params)
        if p["lo"] > p["hi"]:
            raise UsageError(f"campaign key '{where}.lo' is above '{where}.hi'")
        if dist == "normal" and p["sd"] <= 0.0:
            raise UsageError(f"campaign key '{where}.sd' must be positive")
    length = schema_key.length if isinstance(schema_key.default, list) else None
    return Dispersion(key, dist, params, length)


def _read_source(source: str) -> tuple[dict[str, Any], Path | None]:
    if source in BUILTIN_SPECS:
        return copy.deepcopy(BUILTIN_SPECS[source]) | {"name": source}, None
    path = Path(source)
    if not path.is_file():
        raise UsageError(f"no campaign '{source}': not a built-in "
                         f"({', '.join(BUILTIN_SPECS)}) nor a file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise UsageError(f"{path}: not a valid TOML campaign spec: {exc}") from None
    data.setdefault("name", path.stem)
    return data, path.parent


def _apply_sets(data: dict[str, Any], sets: Sequence[str]) -> None:
    """``--set`` items: spec keys (runs=, seed=, sweep.KEY=, dispersions.KEY=, ...) override the
    spec; anything else is a base-scenario key and joins the spec's [set] table."""
    for item in sets:
        if "=" not in item:
            raise UsageError(f"--set needs key=value, got {item!r}")
        path, raw = (s.strip() for s in item.split("=", 1))
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
        head, _, rest = path.partition(".")
        if head in ("sweep", "dispersions", "set") and rest:
            data.setdefault(head, {})[rest] = value
        elif head in SPEC_KEYS and not rest:
            data[head] = value
        else:
            data.setdefault("set", {})[path] = value


def load_spec(source: str, sets: Sequence[str] = (), runs: int | None = None) -> CampaignSpec:
    """A built-in name or a TOML file, then ``--set`` and ``--runs``; every key is checked and
    every sweep point's scenario is built once, so a bad spec fails before anything runs."""
    data, folder = _read_source(source)
    _apply_sets(data, sets)
    if runs is not None:
        data["runs"] = runs
    unknown = [k for k in data if k not in SPEC_KEYS]
    if unknown:
        raise UsageError(f"unknown campaign key '{unknown[0]}'; known: {', '.join(SPEC_KEYS)}")
    base = data.get("base")
    if not isinstance(base, str):
        raise UsageError("campaign key 'base' must name a built-in scenario or a scenario file")
    if base not in SCENARIO_BUILTINS and folder is not None and not Path(base).is_absolute():
        base = str(folder / base)
    n = data.get("runs", 1)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise UsageError(f"campaign key 'runs' must be a positive integer, got {n!r}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise UsageError(f"campaign key 'seed' must be a non-negative integer, got {seed!r}")
    if not isinstance(data.get("replay", True), bool):
        raise UsageError("campaign key 'replay' must be true or false")
    keep = data.get("keep", "summary")
    if keep not in KEEP:
        raise UsageError(f"campaign key 'keep' = {keep!r} is not one of {', '.join(KEEP)}")
    for table in ("set", "sweep", "dispersions"):
        if not isinstance(data.get(table, {}), Mapping):
            raise UsageError(f"campaign key '{table}' must be a table")
    sets_t = tuple(f"{k}={toml_literal(v)}" for k, v in data.get("set", {}).items())
    sweep = []
    for key, values in data.get("sweep", {}).items():
        _scenario_key(key, f"sweep.{key}")
        if not isinstance(values, list) or not values:
            raise UsageError(f"campaign key 'sweep.{key}' must be a non-empty list of values")
        sweep.append((key, tuple(values)))
    dispersions = tuple(_dispersion(k, v) for k, v in data.get("dispersions", {}).items())
    both = {k for k, _ in sweep} & {d.key for d in dispersions}
    if both:
        raise UsageError(f"campaign key 'dispersions.{sorted(both)[0]}' is also swept")
    spec = CampaignSpec(
        name=str(data.get("name", "campaign")), description=str(data.get("description", "")),
        source=source, base=base, runs=n, seed=seed, replay=data.get("replay", True), keep=keep,
        sets=sets_t, sweep=tuple(sweep), dispersions=dispersions, cli_sets=tuple(sets),
        toml=tomli_w.dumps({k: v for k, v in data.items() if v != {}}),
    )
    _check_scenarios(spec)
    return spec


def _check_scenarios(spec: CampaignSpec) -> None:
    """Build the scenario of the first run of every sweep point (ScenarioError names the key)."""
    for index in range(min(len(spec.points), spec.total_runs)):
        p = plan(spec, index)
        try:
            p.scenario(spec)
        except ScenarioError as exc:
            raise UsageError(f"campaign '{spec.name}' run {index}: {exc}") from None


def check_size(spec: CampaignSpec, yes: bool) -> None:
    """Refuse more than ``MAX_RUNS_WITHOUT_YES`` runs unless the user said --yes."""
    if spec.total_runs > MAX_RUNS_WITHOUT_YES and not yes:
        raise UsageError(f"campaign key 'runs': {spec.total_runs} runs is above "
                         f"{MAX_RUNS_WITHOUT_YES}; add --yes to run them")
