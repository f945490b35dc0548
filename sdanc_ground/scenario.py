"""Scenario files (TOML), the built-in scenarios, ``--set`` overrides and seeded dispersions.

A scenario is a small TOML document. Every key has a type and a range in the schema
(``scenario_schema.py``, whose defaults come from ``params.py``); unknown keys and out-of-range
values are refused with a one-line message that names the key, and so is a scenario the wire
cannot carry (``check_wire``). People's units (rpm, degrees, mrad) appear only here;
``Scenario`` turns them into the SI parameter dataclasses of ``params.py``.

Sections: top level (name, description, duration_s, seed), ``spacecraft``, ``initial``,
``actuators``, ``sensors``, ``dissipation``, ``sun`` (the truth), ``controller`` (the onboard
parameter load: what the onboard software assumes, its own copies of the nominal spacecraft),
``telemetry``, ``dispersion`` and an array of ``[[faults]]`` tables.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .errors import ScenarioError, UsageError
from .params import RPM, ControllerParams, PlantParams
from .scenario_schema import FAULT_KEYS, SCHEMA, build, check_faults, merge, show
from .telemetry.contract import check_sensor_config

__all__ = ["BUILTINS", "FAULT_KEYS", "ONBOARD_LOAD_KEY", "SCHEMA", "Scenario", "builtin_names",
           "check_wire", "deep_update", "describe_builtins", "load_scenario", "loads_toml",
           "onboard_params", "parse_set", "read_toml"]

MAX_KEY_DEPTH = 4
"""Most dotted parts in a --set key: ``detectors.<detector>.<field>`` needs 3; deeper is a typo
or a crafted key (and would recurse in the overlay)."""
MAX_TOML_BYTES = 1 << 20
"""Largest scenario or parameter file read, bytes (a resolved scenario is about 1.5 KB)."""
ONBOARD_LOAD_KEY = "onboard_parameters"
"""Recording metadata key of the onboard parameter load (``Scenario.onboard_toml``)."""
"""The acc_sample fields that carry the accelerometer accumulators."""


BUILTINS: dict[str, dict[str, Any]] = {
    "torque-free": {
        "description": "no thrusters, no dissipation: 60 rpm, 3 deg nutation, 120 s",
        "duration_s": 120.0,
        "initial": {"spin_rpm": 60.0, "nutation_deg": 3.0},
        "actuators": {"thrusters_enabled": False},
    },
    "nominal": {
        "description": "spin-down 70 -> 1 rpm from 3.5 deg; sun sensor out of eclipse at 240 s",
        "duration_s": 900.0,
        "initial": {"spin_rpm": 70.0, "nutation_deg": 3.5, "nutation_phase_deg": 30.0},
        "sun": {"elevation_deg": 20.0, "azimuth_deg": 40.0, "eclipse_exit_s": 240.0},
    },
    "paper-fig4-5": {
        "description": "Figs. 4-5: actual 40 rpm, onboard estimate 50 rpm, 30 deg nutation",
        "duration_s": 60.0,
        "initial": {"spin_rpm": 40.0, "nutation_deg": 30.0},
        "controller": {"initial_spin_rpm": 50.0},
        "sun": {"eclipse_exit_s": 1e5},
    },
    "paper-fig6-7": {
        "description": "Figs. 6-7: low spin rates, 10 -> 1 rpm with the sun sensor, 3 deg nutation",
        "duration_s": 400.0,
        "initial": {"spin_rpm": 10.0, "nutation_deg": 3.0},
        "sun": {"elevation_deg": 10.0, "eclipse_exit_s": 0.0},
    },
    "paper-fig8-9": {
        "description": "Figs. 8-9: 60 rpm, 3 deg, 2.5 W at 3 deg (stable), no spin-down",
        "duration_s": 120.0,
        "initial": {"spin_rpm": 60.0, "nutation_deg": 3.0},
        "dissipation": {"power_w": 2.5, "reference_nutation_deg": 3.0},
        "controller": {"spin_down": False},
        "sun": {"eclipse_exit_s": 1e5},
    },
    "paper-fig10": {
        "description": "Fig. 10: as Figs. 8-9 at 2.8 W (unstable: not enough control torque)",
        "duration_s": 120.0,
        "initial": {"spin_rpm": 60.0, "nutation_deg": 3.0},
        "dissipation": {"power_w": 2.8, "reference_nutation_deg": 3.0},
        "controller": {"spin_down": False},
        "sun": {"eclipse_exit_s": 1e5},
    },
    "dissipation-3w": {
        "description": "60 rpm, 3 deg, 3 W at 3 deg: beyond the 2.5 W stability limit",
        "duration_s": 150.0,
        "initial": {"spin_rpm": 60.0, "nutation_deg": 3.0},
        "dissipation": {"power_w": 3.0, "reference_nutation_deg": 3.0},
        "controller": {"spin_down": False},
        "sun": {"eclipse_exit_s": 1e5},
    },
    "acc-failure": {
        "description": "nominal spin-down; accelerometer 2 dies (count frozen, unflagged) at 300 s",
        "duration_s": 900.0,
        "initial": {"spin_rpm": 70.0, "nutation_deg": 3.5, "nutation_phase_deg": 30.0},
        "sun": {"elevation_deg": 20.0, "azimuth_deg": 40.0, "eclipse_exit_s": 240.0},
        "faults": [{"kind": "acc_dead", "accelerometer": 2, "t_s": 300.0}],
    },
    "sun-dropout": {
        "description": "nominal spin-down; the sun sensor gives no pulse from 400 to 430 s",
        "duration_s": 600.0,
        "initial": {"spin_rpm": 70.0, "nutation_deg": 3.5, "nutation_phase_deg": 30.0},
        "sun": {"elevation_deg": 20.0, "azimuth_deg": 40.0, "eclipse_exit_s": 240.0},
        "faults": [{"kind": "sun_dropout", "t_s": 400.0, "t_end_s": 430.0}],
    },
    "thruster-failure": {
        "description": "60 rpm, 3 deg; the axial thrusters' wiring is swapped from 20 s",
        "duration_s": 90.0,
        "initial": {"spin_rpm": 60.0, "nutation_deg": 3.0},
        "controller": {"spin_down": False},
        "sun": {"eclipse_exit_s": 1e5},
        "faults": [{"kind": "axial_thruster", "thruster": 0, "t_s": 20.0, "mode": "swapped"}],
    },
    "fixture": {
        "description": "20 s at 60 rpm with sun pulses from 5 s: the golden telemetry fixtures",
        "duration_s": 20.0,
        "initial": {"spin_rpm": 60.0, "nutation_deg": 3.0},
        "sun": {"elevation_deg": 10.0, "eclipse_exit_s": 5.0},
    },
}


@dataclass(frozen=True)
class Scenario:
    """A validated, fully resolved scenario (people's units, as in the file)."""

    data: Mapping[str, Any]

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, given: Mapping[str, Any]) -> Scenario:
        """Check ``given`` against ``SCHEMA`` and the wire contract; fill in every default."""
        data = merge(SCHEMA, given, "")
        data["faults"] = check_faults(given.get("faults", []))
        if data["controller"]["initial_spin_rpm"] is None:
            data["controller"]["initial_spin_rpm"] = data["initial"]["spin_rpm"]
        check_prolate(data["spacecraft"], "spacecraft")
        check_prolate(data["controller"], "controller")
        check_wire(data)
        return cls(data)

    def section(self, name: str) -> Mapping[str, Any]:
        return self.data[name]

    @property
    def name(self) -> str:
        return self.data["name"]

    @property
    def duration_s(self) -> float:
        return self.data["duration_s"]

    @property
    def seed(self) -> int:
        return self.data["seed"]

    def to_toml(self) -> str:
        """The resolved scenario as TOML; loading it reproduces the run exactly."""
        data = {k: v for k, v in self.data.items() if not (k == "faults" and not v)}
        return tomli_w.dumps(data)

    # --- the onboard parameter load -----------------------------------------------------------
    def onboard_load(self) -> dict[str, Any]:
        """The ``[controller]`` section as loaded onboard (people's units): what a recording
        carries and the rerun needs. With the thrusters disabled the spin-down is held off."""
        load = dict(self.data["controller"])
        load["spin_down"] = load["spin_down"] and self.data["actuators"]["thrusters_enabled"]
        return load

    def onboard_toml(self) -> str:
        """The onboard parameter load as a TOML document with one ``[controller]`` table."""
        return tomli_w.dumps({"controller": self.onboard_load()})

    # --- SI parameters ------------------------------------------------------------------------
    def plant_params(self) -> PlantParams:
        """The true spacecraft, SI."""
        return build(PlantParams, self.data)

    def controller_params(self) -> ControllerParams:
        """What the onboard SDANC is loaded with, SI."""
        return build(ControllerParams, {"controller": self.onboard_load()})

    @property
    def initial_spin(self) -> float:
        """True initial spin rate, rad/s."""
        return self.data["initial"]["spin_rpm"] * RPM


def onboard_params(load: Mapping[str, Any], default_spin_rpm: float) -> ControllerParams:
    """ControllerParams from an onboard parameter load (the keys of ``[controller]``, checked).

    ``default_spin_rpm`` is the initial spin estimate when the load does not give one.
    """
    section = merge(SCHEMA["controller"], load, "controller.")
    check_prolate(section, "controller")
    if section["initial_spin_rpm"] is None:
        section["initial_spin_rpm"] = float(default_spin_rpm)
    return build(ControllerParams, {"controller": section})


def check_prolate(section: Mapping[str, Any], name: str) -> None:
    """Refuse inertias of a table (``spacecraft`` or ``controller``, kg*m^2) that are not a prolate
    spinner's, iz below ix and iy: the SDANC's model (eq. 23: A > 0 > B, nutation ratio
    sqrt(-A B)) exists only there (one-line ScenarioError)."""
    if not section["iz_kgm2"] < min(section["ix_kgm2"], section["iy_kgm2"]):
        raise ScenarioError(f"scenario key '{name}.iz_kgm2' = {show(section['iz_kgm2'])} must be "
                            f"below {name}.ix_kgm2 = {show(section['ix_kgm2'])} and "
                            f"{name}.iy_kgm2 = {show(section['iy_kgm2'])} (the SDANC is for a "
                            "prolate spinner)")


def check_wire(data: Mapping[str, Any]) -> None:
    """Refuse a scenario whose telemetry the wire contract cannot carry (one-line ScenarioError):
    accelerometer counts of ``sensors.acc_counter_bits`` and stuck-bit faults must fit the
    wire's count range (``telemetry.contract.check_sensor_config``)."""
    stuck = [(int(f.get("mask", 0)), int(f.get("value", 0))) for f in data.get("faults", [])
             if f.get("kind") == "acc_stuck_bits"]
    try:
        check_sensor_config(data["sensors"]["acc_counter_bits"], stuck)
    except UsageError as exc:
        raise ScenarioError(f"scenario key {exc}") from None


# --- loading, overrides, dispersions -----------------------------------------------------------


def builtin_names() -> list[str]:
    return list(BUILTINS)


def describe_builtins() -> list[tuple[str, str]]:
    return [(name, spec.get("description", "")) for name, spec in BUILTINS.items()]


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """A TOML document from a regular file of at most MAX_TOML_BYTES; one-line ScenarioError
    naming ``path`` (and ``what`` it should be) for anything unreadable or too deeply nested."""
    if not path.is_file():
        raise ScenarioError(f"{path}: not a regular file ({what})")
    try:
        with path.open("rb") as stream:
            raw = stream.read(MAX_TOML_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read {what}: {exc.strerror or exc}") from None
    if len(raw) > MAX_TOML_BYTES:
        raise ScenarioError(f"{path}: larger than {MAX_TOML_BYTES} bytes: not {what}")
    return loads_toml(raw, f"{path}: not a valid TOML {what}")


def loads_toml(raw: bytes | str, context: str) -> dict[str, Any]:
    """``tomllib.loads`` with its failures (bad syntax, bad UTF-8, nesting too deep for the
    parser, an integer too long to convert) as one-line ScenarioErrors starting with ``context``.
    """
    try:
        text = raw.decode("utf-8") if isinstance(raw, bytes) else raw
        return tomllib.loads(text)
    except RecursionError:
        raise ScenarioError(f"{context}: nested too deeply") from None
    except (UnicodeDecodeError, ValueError) as exc:  # TOMLDecodeError is a ValueError
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ScenarioError(f"{context}: {first[:80]}") from None


def parse_set(assignments: Sequence[str]) -> dict[str, Any]:
    """Turn ``["initial.spin_rpm=65", "faults=[]"]`` into a nested override dict.

    Values are TOML literals (``65``, ``true``, ``"riccati"``, ``[0, 0, 0.01]``); a bare word that
    is not valid TOML is taken as a string. A later ``--set`` of the same key wins; a key that is
    both a value and a table (``a=1`` and ``a.b=2``) is refused.
    """
    out: dict[str, Any] = {}
    for item in assignments:
        if "=" not in item:
            raise ScenarioError(f"--set needs key=value, got {show(item)}")
        path, raw = item.split("=", 1)
        parts = [p.strip() for p in path.split(".")]
        if not all(parts):
            raise ScenarioError(f"--set {show(path)}: empty key part")
        if len(parts) > MAX_KEY_DEPTH:
            raise ScenarioError(f"--set {show(path)}: deeper than {MAX_KEY_DEPTH} parts")
        key = ".".join(parts)
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
        except (RecursionError, ValueError):
            raise ScenarioError(f"--set {key}: value cannot be read (too deep or too long)") \
                from None
        node = out
        for i, part in enumerate(parts[:-1]):
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                above = ".".join(parts[:i + 1])
                raise ScenarioError(f"--set {key}: '{above}' is set to a value by another "
                                    "--set, not a table")
        if isinstance(node.get(parts[-1]), dict):
            raise ScenarioError(f"--set {key}: '{key}' is a table set by another --set")
        node[parts[-1]] = value
    return out


def deep_update(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """Overlay ``over`` onto ``base`` table by table (``base`` is updated and returned)."""
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(base.get(k), Mapping):
            base[k] = deep_update(dict(base[k]), v)
        else:
            base[k] = v
    return base


def _apply_dispersion(data: dict[str, Any]) -> dict[str, Any]:
    """Draw the dispersed truth of the checked ``data`` from its seed; zero the dispersion.

    The draws are uniform within the stated bounds: spin rate +-frac, misalignment magnitude up to
    the bound with a random sign, a centre-of-mass offset of random direction up to the bound, and
    each thruster's level error within +-frac. The onboard load is not drawn: its initial spin
    estimate stays the nominal one.
    """
    d = data["dispersion"]
    if not any(d.values()):
        return data
    rng = np.random.default_rng(data["seed"])
    initial, sensors = data["initial"], data["sensors"]
    sc, act = data["spacecraft"], data["actuators"]
    frac = d["spin_rate_frac"]
    if frac:
        initial["spin_rpm"] = initial["spin_rpm"] * (1.0 + rng.uniform(-frac, frac))
    mis = d["misalignment_max_mrad"]
    if mis:
        sensors["acc_misalignment_mrad"] = float(rng.uniform(-mis, mis))
    cm = d["cm_offset_max_m"]
    if cm:
        v = rng.normal(size=3)
        sc["cm_offset_m"] = [float(x) for x in v / np.linalg.norm(v) * rng.uniform(0.0, cm)]
    tf = d["thrust_frac"]
    if tf:
        act["spin_thrust_error"] = [float(x) for x in rng.uniform(-tf, tf, 2)]
        act["axial_thrust_error"] = [float(x) for x in rng.uniform(-tf, tf, 2)]
    data["dispersion"] = {k: 0.0 for k in SCHEMA["dispersion"]}
    return data


def load_scenario(
    source: str | Path, overrides: Sequence[str] = (), seed: int | None = None
) -> Scenario:
    """A built-in name or a TOML file, then ``--set`` overrides, ``--seed`` and dispersions.

    Everything is checked before any draw: a bad value is a one-line ScenarioError, never a
    failure inside the random generator.
    """
    text_source = str(source)
    if text_source in BUILTINS:
        data: dict[str, Any] = copy.deepcopy(BUILTINS[text_source])
        data["name"] = text_source
    else:
        path = Path(text_source)
        if not path.exists():
            raise ScenarioError(
                f"no scenario '{text_source}': not a built-in ({', '.join(BUILTINS)}) nor a file"
            )
        data = read_toml(path, "scenario")
        data.setdefault("name", path.stem)
    data = deep_update(data, parse_set(overrides))
    if seed is not None:
        data["seed"] = seed
    checked = copy.deepcopy(dict(Scenario.from_dict(data).data))
    return Scenario.from_dict(_apply_dispersion(checked))
