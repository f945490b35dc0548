"""The scenario schema: every key's type, range and default, and the checks that name the key.

Keys that have a parameter in ``params.py`` are declared with :func:`param`: their default,
range, choices and reason come from that dataclass field (the only place a default is written),
converted to the people's unit the key names (rpm, deg, mrad, ms) by a :class:`Unit`. Keys with
no parameter behind them (the initial state, dissipation, sun geometry, telemetry, dispersions,
faults) are declared here with :class:`Key` directly.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from .errors import ScenarioError
from .params import DEG, ControllerParams, PlantParams, StateTelemetry

_NUM = (int, float)
SHOWN_CHARS = 40
"""Longest value shown in an error message (a crafted value must not flood the terminal)."""


@dataclass(frozen=True)
class Unit:
    """A people's unit of a scenario key and its conversion to the SI unit of the parameter."""

    name: str
    to_si: Callable[[float], float]
    from_si: Callable[[float], float]


MRAD = Unit("mrad", lambda v: v * 1e-3, lambda v: v / 1e-3)
MS = Unit("ms", lambda v: v / 1000.0, lambda v: v * 1000.0)
DEG_PER_S2 = Unit("deg/s^2", lambda v: v * DEG, lambda v: v / DEG)


@dataclass(frozen=True)
class Key:
    """One scenario key: its default, type and inclusive range (each element of a list).

    ``owner`` and ``target`` name the parameter the key sets (``PlantParams``,
    ``"inertia.ix"``), ``unit`` converts the key's value to it (None: the same unit).
    """

    default: Any
    kind: type | tuple[type, ...]
    lo: float | None = None
    hi: float | None = None
    length: int | None = None
    choices: tuple[str, ...] | None = None
    doc: str = ""
    owner: type | None = None
    target: str | None = None
    unit: Unit | None = None

    def to_si(self, value: Any) -> Any:
        """The parameter value of a checked scenario value (lists become tuples)."""
        if isinstance(value, list):
            return tuple(self.to_si(v) for v in value)
        return value if self.unit is None or value is None else self.unit.to_si(value)


def _people(value: float, unit: Unit | None, kind: Any) -> Any:
    """An SI value in the key's unit, rounded to 12 digits so that 0.012 rad reads 12 mrad."""
    if unit is not None:
        value = unit.from_si(value)
    if kind is int:
        return int(round(value))
    return float(f"{value:.12g}") if isinstance(value, float) else value


_DEFAULT = object()


def param(owner: type, target: str, unit: Unit | None = None, *, kind: Any = None,
          default: Any = _DEFAULT, doc: str = "") -> Key:
    """The scenario key of the parameter ``owner.target`` (dotted into nested dataclasses)."""
    instance: Any = owner()
    cls: Any = owner
    *parents, name = target.split(".")
    for part in parents:
        instance = getattr(instance, part)
        cls = type(instance)
    spec = {f.name: f for f in dataclasses.fields(cls)}[name]
    meta = spec.metadata["setting"]
    hint = typing.get_type_hints(cls)[name]
    value = getattr(instance, name)
    if kind is None:
        base = typing.get_args(hint)[0] if typing.get_origin(hint) is tuple else hint
        kind = _NUM if base is float else base
    length = len(value) if isinstance(value, tuple) else None
    if default is _DEFAULT:
        default = ([_people(v, unit, kind) for v in value] if length is not None
                   else _people(value, unit, kind))

    def bound(x: float | None) -> float | None:
        return None if x is None else _people(float(x), unit, kind)

    lo, hi = bound(meta["lo"]), bound(meta["hi"])
    if lo is not None and hi is not None and lo > hi:  # a unit with a negative factor
        lo, hi = hi, lo
    unit_name = unit.name if unit is not None else meta["unit"]
    return Key(default, kind, lo, hi, length, meta["choices"],
               doc or f"{meta['reason']}" + (f", {unit_name}" if unit_name else ""),
               owner, target, unit)


_P, _C = PlantParams, ControllerParams

SCHEMA: dict[str, Any] = {
    "name": Key("custom", str, doc="scenario name"),
    "description": Key("", str),
    "duration_s": Key(120.0, _NUM, 0.05, 172800.0, doc="simulated time, s (up to two days)"),
    "seed": Key(0, int, 0, 2**63 - 1, doc="seed of every random draw"),
    "spacecraft": {
        "ix_kgm2": param(_P, "inertia.ix", doc="true inertia, kg*m^2"),
        "iy_kgm2": param(_P, "inertia.iy"),
        "iz_kgm2": param(_P, "inertia.iz"),
        "mass_kg": param(_P, "mass_kg"),
        "cm_offset_m": param(_P, "cm_offset_m"),
    },
    "initial": {
        "spin_rpm": Key(60.0, _NUM, 0.1, 120.0, doc="true initial spin rate, rpm"),
        "nutation_deg": Key(3.0, _NUM, 0.0, 45.0, doc="true initial nutation angle, deg"),
        "nutation_phase_deg": Key(0.0, _NUM, -360.0, 360.0,
                                  doc="initial angle of the transverse rate from body x, deg"),
    },
    "actuators": {
        "thrusters_enabled": Key(True, bool, doc="false: no thruster ever fires"),
        "spin_thrust_n": param(_P, "spin_thrusters.thrust_n"),
        "spin_lever_m": param(_P, "spin_thrusters.lever_arm_m"),
        "spin_thrust_error": param(_P, "spin_thrusters.thrust_error"),
        "axial_thrust_n": param(_P, "axial_thrusters.thrust_n"),
        "axial_lever_m": param(_P, "axial_thrusters.lever_arm_m"),
        "axial_z_m": param(_P, "axial_thrusters.z_m"),
        "axial_thrust_error": param(_P, "axial_thrusters.thrust_error"),
    },
    "sensors": {
        "acc_radius_m": param(_P, "accelerometers.radius_m"),
        "acc_misalignment_mrad": param(_P, "accelerometers.misalignment_rad", MRAD),
        "acc_resolution_mps": param(_P, "accelerometers.resolution_mps"),
        "acc_counter_bits": param(_P, "accelerometers.counter_bits"),
        "sun_clock_width_deg": param(_P, "sun_sensor.clock_width_deg"),
        "sun_mount_azimuth_deg": param(_P, "sun_sensor.mount_azimuth_deg"),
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
    # What the onboard software is loaded with: its own copies, which may differ from the truth.
    "controller": {
        "initial_spin_rpm": param(_C, "initial_spin_rpm", default=None,
                                  doc="onboard initial spin estimate, rpm (default: the nominal "
                                      "initial spin, before any dispersion)"),
        "initial_alpha_degps2": param(_C, "initial_alpha_z", DEG_PER_S2),
        "gain_form": param(_C, "gain_form"),
        "ix_kgm2": param(_C, "inertia.ix", doc="inertia the onboard software assumes, kg*m^2"),
        "iy_kgm2": param(_C, "inertia.iy"),
        "iz_kgm2": param(_C, "inertia.iz"),
        "mass_kg": param(_C, "mass_kg"),
        "axial_torque_nm": param(_C, "axial_torque_nm"),
        "axial_lever_m": param(_C, "axial_lever_arm_m"),
        "spin_torque_nm": param(_C, "spin_torque_nm"),
        "acc_radius_m": param(_C, "acc_radius_m"),
        "acc_misalignment_mrad": param(_C, "misalignment_rad", MRAD),
        "acc_resolution_mps": param(_C, "acc_resolution_mps"),
        "acc_counter_bits": param(_C, "acc_counter_bits"),
        "cycle_ms": param(_C, "cycle_s", MS, kind=int),
        "deadband_before_sun_mrad": param(_C, "deadband_before_sun_rad", MRAD),
        "deadband_final_mrad": param(_C, "deadband_final_rad", MRAD),
        "deadband_narrow_rate": param(_C, "deadband_narrow_rate"),
        "final_spin_rpm": param(_C, "final_spin_rpm"),
        "spin_down": param(_C, "spin_down_enabled"),
        "k_s": param(_C, "k_s"),
        "alpha_bound_degps2": param(_C, "alpha_bound", DEG_PER_S2),
        "zcd_threshold": param(_C, "zcd_threshold"),
        "rate_floor": param(_C, "rate_floor"),
        "min_on_s": param(_C, "min_on_s"),
        "k4_tau_s": param(_C, "k4_tau_s"),
        "tre_settle_s": param(_C, "tre_settle_s"),
        "ncl_hold_s": param(_C, "ncl_hold_s"),
    },
    "telemetry": {
        "sclk_epoch_ms": Key(1_000_000, int, 0, 2**31),
        "utc_epoch": Key("1989-10-18T18:00:00Z", str, doc="UTC of SCLK epoch (correlation)"),
        "formats": Key(["mcap"], str, choices=("mcap", "blf", "asc", "log", "csv", "trc")),
        "state_period_s": param(StateTelemetry, "state_period_s"),
        "state_words_per_cycle": param(StateTelemetry, "words_per_cycle"),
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


def show(value: Any) -> str:
    """``repr(value)`` cut to SHOWN_CHARS (a huge integer is not even converted whole)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        return f"an integer of {value.bit_length()} bits"
    text = repr(value) if not isinstance(value, list | dict) or len(value) < 8 else \
        f"a {type(value).__name__} of {len(value)} items"
    return text if len(text) <= SHOWN_CHARS else text[:SHOWN_CHARS] + "..."


def check_value(path: str, key: Key, value: Any) -> Any:
    """Type- and range-check one value; returns it normalised (ints to float where numeric)."""
    if key.length is not None or isinstance(key.default, list):
        if not isinstance(value, list):
            raise ScenarioError(f"scenario key '{path}' must be a list, got {show(value)}")
        if key.length is not None and len(value) != key.length:
            raise ScenarioError(f"scenario key '{path}' must have {key.length} elements")
        return [_check_scalar(f"{path}[{i}]", key, v) for i, v in enumerate(value)]
    return _check_scalar(path, key, value)


def _check_scalar(path: str, key: Key, value: Any) -> Any:
    if value is None and key.default is None:
        return None
    if isinstance(value, bool) and key.kind is not bool:
        raise ScenarioError(f"scenario key '{path}' must be a number, got {show(value)}")
    if not isinstance(value, key.kind):
        want = key.kind.__name__ if isinstance(key.kind, type) else "number"
        raise ScenarioError(f"scenario key '{path}' must be {want}, got {show(value)}")
    if key.choices is not None and value not in key.choices:
        raise ScenarioError(f"scenario key '{path}' must be one of {', '.join(key.choices)}")
    if key.kind == _NUM:
        try:
            value = float(value)
        except OverflowError:
            raise ScenarioError(f"scenario key '{path}' = {show(value)} is too large") from None
        if not math.isfinite(value):
            raise ScenarioError(f"scenario key '{path}' must be finite")
    if key.lo is not None and value < key.lo or key.hi is not None and value > key.hi:
        raise ScenarioError(
            f"scenario key '{path}' = {show(value)} is outside [{key.lo}, {key.hi}]")
    return value


def merge(schema: Mapping[str, Any], given: Mapping[str, Any], prefix: str) -> dict[str, Any]:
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
            out[name] = merge(spec, sub, path + ".")
        else:
            value = given.get(name, copy.deepcopy(spec.default))
            out[name] = check_value(path, spec, value)
    return out


def check_faults(faults: Any) -> list[dict[str, Any]]:
    """The ``[[faults]]`` array, each table checked against its kind's keys."""
    if not isinstance(faults, list):
        raise ScenarioError("scenario key 'faults' must be an array of tables ([[faults]])")
    out = []
    for i, fault in enumerate(faults):
        where = f"faults[{i}]"
        if not isinstance(fault, Mapping) or "kind" not in fault:
            raise ScenarioError(f"scenario key '{where}' needs a 'kind'")
        kind = fault["kind"]
        if not isinstance(kind, str) or kind not in FAULT_KEYS:
            raise ScenarioError(
                f"scenario key '{where}.kind' = {show(kind)} is not one of {', '.join(FAULT_KEYS)}"
            )
        rest = {k: v for k, v in fault.items() if k != "kind"}
        out.append({"kind": kind, **merge(FAULT_KEYS[kind], rest, where + ".")})
    return out


def build(owner: type, data: Mapping[str, Any]) -> Any:
    """``owner`` (a parameter dataclass) from the checked scenario ``data``: every key of the
    schema whose owner it is sets its target, converted to SI; other fields keep their defaults.
    """
    values: dict[str, Any] = {}
    for section, keys in SCHEMA.items():
        if not isinstance(keys, dict) or section not in data:
            continue
        for name, key in keys.items():
            if key.owner is owner and name in data[section]:
                values[key.target] = key.to_si(data[section][name])
    return _construct(owner, values)


def _construct(cls: Any, values: Mapping[str, Any]) -> Any:
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for path, value in values.items():
        head, _, rest = path.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            kwargs[head] = value
    for head, sub in nested.items():
        kwargs[head] = _construct(hints[head], sub)
    return cls(**kwargs)
