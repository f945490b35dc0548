"""Scenario files (TOML), the built-in scenarios, ``--set`` overrides and seeded dispersions.

A scenario is a small TOML document. Every key has a type and a range in ``SCHEMA``; unknown keys
and out-of-range values are refused with a message that names the key. People's units (rpm,
degrees, mrad) appear only here; ``Scenario`` turns them into the SI parameter dataclasses of
``params.py``.

Sections: top level (name, description, duration_s, seed), ``spacecraft``, ``initial``,
``actuators``, ``sensors``, ``dissipation``, ``sun``, ``controller``, ``telemetry``,
``dispersion`` and an array of ``[[faults]]`` tables.
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .errors import ScenarioError
from .params import (
    DEG,
    RPM,
    AccelerometerGeometry,
    AxialThrusters,
    ControllerParams,
    Inertia,
    PlantParams,
    SpinThrusters,
    SunSensorGeometry,
)


@dataclass(frozen=True)
class Key:
    """One scenario key: its default, type and inclusive range (each element of a list)."""

    default: Any
    kind: type | tuple[type, ...]
    lo: float | None = None
    hi: float | None = None
    length: int | None = None
    choices: tuple[str, ...] | None = None
    doc: str = ""


_NUM = (int, float)

SCHEMA: dict[str, Any] = {
    "name": Key("custom", str, doc="scenario name"),
    "description": Key("", str),
    "duration_s": Key(120.0, _NUM, 0.05, 36000.0, doc="simulated time, s"),
    "seed": Key(0, int, 0, 2**63 - 1, doc="seed of every random draw"),
    "spacecraft": {
        "ix_kgm2": Key(4980.0, _NUM, 1.0, 1e6),
        "iy_kgm2": Key(5020.0, _NUM, 1.0, 1e6),
        "iz_kgm2": Key(3000.0, _NUM, 1.0, 1e6),
        "mass_kg": Key(3500.0, _NUM, 1.0, 1e6),
        "cm_offset_m": Key([0.0, 0.0, 0.0], _NUM, -0.1, 0.1, length=3),
    },
    "initial": {
        "spin_rpm": Key(60.0, _NUM, 0.1, 120.0, doc="true initial spin rate, rpm"),
        "nutation_deg": Key(3.0, _NUM, 0.0, 45.0, doc="true initial nutation angle, deg"),
        "nutation_phase_deg": Key(0.0, _NUM, -360.0, 360.0,
                                  doc="initial angle of the transverse rate from body x, deg"),
    },
    "actuators": {
        "thrusters_enabled": Key(True, bool, doc="false: no thruster ever fires"),
        "spin_thrust_n": Key(9.0, _NUM, 0.0, 1000.0),
        "spin_lever_m": Key(1.5, _NUM, 0.0, 20.0),
        "spin_thrust_error": Key([0.0, 0.0], _NUM, -0.2, 0.2, length=2),
        "axial_thrust_n": Key(20.0, _NUM, 0.0, 1000.0),
        "axial_lever_m": Key(2.0, _NUM, 0.0, 20.0),
        "axial_z_m": Key(0.0, _NUM, -20.0, 20.0),
        "axial_thrust_error": Key([0.0, 0.0], _NUM, -0.2, 0.2, length=2),
    },
    "sensors": {
        "acc_radius_m": Key(1.0, _NUM, 0.01, 20.0),
        "acc_misalignment_mrad": Key(12.0, _NUM, -50.0, 50.0),
        "acc_resolution_mps": Key(0.002, _NUM, 1e-6, 1.0),
        "acc_counter_bits": Key(10, int, 6, 16),
        "sun_clock_width_deg": Key(10.0, _NUM, 0.1, 90.0),
        "sun_mount_azimuth_deg": Key(0.0, _NUM, -360.0, 360.0),
    },
    "dissipation": {
        "power_w": Key(0.0, _NUM, 0.0, 100.0, doc="dissipated power at the reference nutation, W"),
        "reference_nutation_deg": Key(3.0, _NUM, 0.01, 45.0),
    },
    "sun": {
        "elevation_deg": Key(0.0, _NUM, -89.0, 89.0,
                             doc="sun above the plane normal to the initial angular momentum, deg"),
        "azimuth_deg": Key(0.0, _NUM, -360.0, 360.0),
        "eclipse_exit_s": Key(0.0, _NUM, 0.0, 1e6, doc="no sun pulses before this time, s"),
    },
    "controller": {
        "initial_spin_rpm": Key(None, _NUM, 0.1, 120.0,
                                doc="onboard initial spin estimate, rpm (default: the true one)"),
        "initial_alpha_degps2": Key(0.0, _NUM, -5.0, 5.0),
        "gain_form": Key("onboard", str, choices=("onboard", "riccati")),
        "ix_kgm2": Key(4980.0, _NUM, 1.0, 1e6, doc="inertia the onboard software assumes"),
        "iy_kgm2": Key(5020.0, _NUM, 1.0, 1e6),
        "iz_kgm2": Key(3000.0, _NUM, 1.0, 1e6),
        "acc_radius_m": Key(1.0, _NUM, 0.01, 20.0),
        "acc_misalignment_mrad": Key(12.0, _NUM, -50.0, 50.0),
        "cycle_ms": Key(50, int, 10, 1000),
        "deadband_before_sun_mrad": Key(30.0, _NUM, 0.1, 500.0),
        "deadband_final_mrad": Key(2.0, _NUM, 0.1, 500.0),
        "final_spin_rpm": Key(1.0, _NUM, 0.0, 120.0),
        "spin_down": Key(True, bool),
    },
    "telemetry": {
        "sclk_epoch_ms": Key(1_000_000, int, 0, 2**31),
        "utc_epoch": Key("1989-10-18T18:00:00Z", str, doc="UTC of SCLK epoch (correlation)"),
        "formats": Key(["mcap"], str, choices=("mcap", "blf", "asc", "log", "csv", "trc")),
    },
    "dispersion": {
        "spin_rate_frac": Key(0.0, _NUM, 0.0, 0.2, doc="initial spin drawn within +-this fraction"),
        "misalignment_max_mrad": Key(0.0, _NUM, 0.0, 12.0),
        "cm_offset_max_m": Key(0.0, _NUM, 0.0, 0.02),
        "thrust_frac": Key(0.0, _NUM, 0.0, 0.1),
    },
}

FAULT_KEYS: dict[str, dict[str, Key]] = {
    "acc_dead": {
        "accelerometer": Key(2, int, 1, 2),
        "t_s": Key(0.0, _NUM, 0.0, 1e6),
        "flagged": Key(False, bool, doc="the sensor's health bit reports the failure"),
    },
    "acc_bias": {
        "accelerometer": Key(2, int, 1, 2),
        "t_s": Key(0.0, _NUM, 0.0, 1e6),
        "bias_mps2": Key(0.05, _NUM, -100.0, 100.0),
        "flagged": Key(False, bool),
    },
    "axial_thruster": {
        "thruster": Key(0, int, -1, 1, doc="+1, -1, or 0 for both"),
        "t_s": Key(0.0, _NUM, 0.0, 1e6),
        "mode": Key("dead", str, choices=("dead", "swapped")),
    },
    "sun_dropout": {
        "t_s": Key(0.0, _NUM, 0.0, 1e6),
        "t_end_s": Key(1e6, _NUM, 0.0, 1e6),
    },
    "acc_stuck_bits": {
        "accelerometer": Key(2, int, 1, 2),
        "t_s": Key(0.0, _NUM, 0.0, 1e6),
        "mask": Key(1, int, 1, 2**16 - 1),
        "value": Key(0, int, 0, 2**16 - 1),
        "flagged": Key(False, bool),
    },
}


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


def _check_value(path: str, key: Key, value: Any) -> Any:
    """Type- and range-check one value; returns it normalised (ints to float where numeric)."""
    if key.length is not None or isinstance(key.default, list):
        if not isinstance(value, list):
            raise ScenarioError(f"scenario key '{path}' must be a list, got {value!r}")
        if key.length is not None and len(value) != key.length:
            raise ScenarioError(f"scenario key '{path}' must have {key.length} elements")
        return [_check_scalar(f"{path}[{i}]", key, v) for i, v in enumerate(value)]
    return _check_scalar(path, key, value)


def _check_scalar(path: str, key: Key, value: Any) -> Any:
    if value is None and key.default is None:
        return None
    if isinstance(value, bool) and key.kind is not bool:
        raise ScenarioError(f"scenario key '{path}' must be a number, got {value!r}")
    if not isinstance(value, key.kind):
        want = key.kind.__name__ if isinstance(key.kind, type) else "number"
        raise ScenarioError(f"scenario key '{path}' must be {want}, got {value!r}")
    if key.choices is not None and value not in key.choices:
        raise ScenarioError(f"scenario key '{path}' must be one of {', '.join(key.choices)}")
    if key.kind == _NUM:
        value = float(value)
        if not math.isfinite(value):
            raise ScenarioError(f"scenario key '{path}' must be finite")
    if key.lo is not None and value < key.lo or key.hi is not None and value > key.hi:
        raise ScenarioError(f"scenario key '{path}' = {value!r} is outside [{key.lo}, {key.hi}]")
    return value


def _merge(schema: Mapping[str, Any], given: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    """Defaults of ``schema`` overlaid with ``given``, every key checked."""
    out: dict[str, Any] = {}
    for name in given:
        if name not in schema and not (prefix == "" and name == "faults"):
            raise ScenarioError(f"unknown scenario key '{prefix}{name}'")
    for name, spec in schema.items():
        path = prefix + name
        if isinstance(spec, dict):
            sub = given.get(name, {})
            if not isinstance(sub, Mapping):
                raise ScenarioError(f"scenario key '{path}' must be a table")
            out[name] = _merge(spec, sub, path + ".")
        else:
            value = given.get(name, copy.deepcopy(spec.default))
            out[name] = _check_value(path, spec, value)
    return out


def _check_faults(faults: Any) -> list[dict[str, Any]]:
    if not isinstance(faults, list):
        raise ScenarioError("scenario key 'faults' must be an array of tables ([[faults]])")
    out = []
    for i, fault in enumerate(faults):
        where = f"faults[{i}]"
        if not isinstance(fault, Mapping) or "kind" not in fault:
            raise ScenarioError(f"scenario key '{where}' needs a 'kind'")
        kind = fault["kind"]
        if kind not in FAULT_KEYS:
            raise ScenarioError(
                f"scenario key '{where}.kind' = {kind!r} is not one of {', '.join(FAULT_KEYS)}"
            )
        rest = {k: v for k, v in fault.items() if k != "kind"}
        out.append({"kind": kind, **_merge(FAULT_KEYS[kind], rest, where + ".")})
    return out


@dataclass(frozen=True)
class Scenario:
    """A validated, fully resolved scenario (people's units, as in the file)."""

    data: Mapping[str, Any]

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, given: Mapping[str, Any]) -> Scenario:
        """Check ``given`` against ``SCHEMA`` and fill in every default."""
        data = _merge(SCHEMA, given, "")
        data["faults"] = _check_faults(given.get("faults", []))
        if data["controller"]["initial_spin_rpm"] is None:
            data["controller"]["initial_spin_rpm"] = data["initial"]["spin_rpm"]
        sc = data["spacecraft"]
        if not sc["iz_kgm2"] < min(sc["ix_kgm2"], sc["iy_kgm2"]):
            raise ScenarioError("scenario key 'spacecraft.iz_kgm2' must be below ix and iy "
                                "(the SDANC is for a prolate spinner)")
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

    # --- SI parameters ------------------------------------------------------------------------
    def plant_params(self) -> PlantParams:
        """The true spacecraft, SI."""
        sc, act, sen = self.data["spacecraft"], self.data["actuators"], self.data["sensors"]
        return PlantParams(
            inertia=Inertia(sc["ix_kgm2"], sc["iy_kgm2"], sc["iz_kgm2"]),
            mass_kg=sc["mass_kg"],
            cm_offset_m=tuple(sc["cm_offset_m"]),
            spin_thrusters=SpinThrusters(
                act["spin_thrust_n"], act["spin_lever_m"], tuple(act["spin_thrust_error"])
            ),
            axial_thrusters=AxialThrusters(
                act["axial_thrust_n"], act["axial_lever_m"], act["axial_z_m"],
                tuple(act["axial_thrust_error"]),
            ),
            accelerometers=AccelerometerGeometry(
                sen["acc_radius_m"], sen["acc_misalignment_mrad"] * 1e-3,
                sen["acc_resolution_mps"], sen["acc_counter_bits"],
            ),
            sun_sensor=SunSensorGeometry(
                sen["sun_clock_width_deg"], 180.0, sen["sun_mount_azimuth_deg"]
            ),
        )

    def controller_params(self) -> ControllerParams:
        """What the onboard SDANC is loaded with, SI."""
        c, act, sen = self.data["controller"], self.data["actuators"], self.data["sensors"]
        return ControllerParams(
            cycle_s=c["cycle_ms"] / 1000.0,
            inertia=Inertia(c["ix_kgm2"], c["iy_kgm2"], c["iz_kgm2"]),
            acc_radius_m=c["acc_radius_m"],
            acc_resolution_mps=sen["acc_resolution_mps"],
            acc_counter_bits=sen["acc_counter_bits"],
            misalignment_rad=c["acc_misalignment_mrad"] * 1e-3,
            axial_torque_nm=act["axial_thrust_n"] * act["axial_lever_m"],
            axial_lever_arm_m=act["axial_lever_m"],
            mass_kg=self.data["spacecraft"]["mass_kg"],
            spin_torque_nm=2.0 * act["spin_thrust_n"] * act["spin_lever_m"],
            initial_spin_rpm=c["initial_spin_rpm"],
            initial_alpha_z=c["initial_alpha_degps2"] * DEG,
            gain_form=c["gain_form"],
            deadband_before_sun_rad=c["deadband_before_sun_mrad"] * 1e-3,
            deadband_final_rad=c["deadband_final_mrad"] * 1e-3,
            final_spin_rpm=c["final_spin_rpm"],
            spin_down_enabled=c["spin_down"] and act["thrusters_enabled"],
        )

    @property
    def initial_spin(self) -> float:
        """True initial spin rate, rad/s."""
        return self.data["initial"]["spin_rpm"] * RPM


# --- loading, overrides, dispersions -----------------------------------------------------------


def builtin_names() -> list[str]:
    return list(BUILTINS)


def describe_builtins() -> list[tuple[str, str]]:
    return [(name, spec.get("description", "")) for name, spec in BUILTINS.items()]


def parse_set(assignments: Sequence[str]) -> dict[str, Any]:
    """Turn ``["initial.spin_rpm=65", "faults=[]"]`` into a nested override dict.

    Values are TOML literals (``65``, ``true``, ``"riccati"``, ``[0, 0, 0.01]``); a bare word that
    is not valid TOML is taken as a string.
    """
    out: dict[str, Any] = {}
    for item in assignments:
        if "=" not in item:
            raise ScenarioError(f"--set needs key=value, got {item!r}")
        path, raw = item.split("=", 1)
        path = path.strip()
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
        node = out
        parts = path.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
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
    """Draw the dispersed truth from the scenario's seed and zero the dispersion section.

    The draws are uniform within the stated bounds: spin rate +-frac, misalignment magnitude up to
    the bound with a random sign, a centre-of-mass offset of random direction up to the bound, and
    each thruster's level error within +-frac.
    """
    d = data.get("dispersion", {})
    if not any(d.get(k, 0.0) for k in SCHEMA["dispersion"]):
        return data
    rng = np.random.default_rng(data.get("seed", 0))
    initial = data.setdefault("initial", {})
    sensors = data.setdefault("sensors", {})
    sc = data.setdefault("spacecraft", {})
    act = data.setdefault("actuators", {})
    frac = float(d.get("spin_rate_frac", 0.0))
    if frac:
        base = float(initial.get("spin_rpm", SCHEMA["initial"]["spin_rpm"].default))
        initial["spin_rpm"] = base * (1.0 + rng.uniform(-frac, frac))
    mis = float(d.get("misalignment_max_mrad", 0.0))
    if mis:
        sensors["acc_misalignment_mrad"] = float(rng.uniform(-mis, mis))
    cm = float(d.get("cm_offset_max_m", 0.0))
    if cm:
        v = rng.normal(size=3)
        sc["cm_offset_m"] = [float(x) for x in v / np.linalg.norm(v) * rng.uniform(0.0, cm)]
    tf = float(d.get("thrust_frac", 0.0))
    if tf:
        act["spin_thrust_error"] = [float(x) for x in rng.uniform(-tf, tf, 2)]
        act["axial_thrust_error"] = [float(x) for x in rng.uniform(-tf, tf, 2)]
    data["dispersion"] = {k: 0.0 for k in SCHEMA["dispersion"]}
    return data


def load_scenario(
    source: str | Path, overrides: Sequence[str] = (), seed: int | None = None
) -> Scenario:
    """A built-in name or a TOML file, then ``--set`` overrides, ``--seed`` and dispersions."""
    text_source = str(source)
    if text_source in BUILTINS:
        data: dict[str, Any] = copy.deepcopy(BUILTINS[text_source])
        data["name"] = text_source
    else:
        path = Path(text_source)
        if not path.is_file():
            raise ScenarioError(
                f"no scenario '{text_source}': not a built-in ({', '.join(BUILTINS)}) nor a file"
            )
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"{path}: not a valid TOML scenario: {exc}") from None
        except RecursionError:
            raise ScenarioError(f"{path}: not a valid TOML scenario: nested too deeply") from None
        data.setdefault("name", path.stem)
    data = deep_update(data, parse_set(overrides))
    if seed is not None:
        data["seed"] = seed
    return Scenario.from_dict(_apply_dispersion(data))
