"""The configure stage: the parameters a replay reruns with, and the raw tunable overrides.

The rerun needs the onboard parameter load, never the truth. In order, later winning:

1. the recording's own load: MCAP metadata ``onboard_parameters`` (a TOML ``[controller]``
   table), or in a v1 recording the whole scenario under ``scenario``, of which only the onboard
   part is taken (``onboard_part``);
2. a ``--params`` TOML file: a ``[controller]`` table (a whole scenario file also works, its
   onboard part is taken), and optionally ``[detectors]``, ``[smoother]``, ``[spin_fit]`` and
   ``[sdanc]`` tables of tunables;
3. ``--set`` overrides: ``controller.<key>`` (scenario units, checked by the scenario schema),
   ``detectors.<detector>.<field>``, ``smoother.<field>``, ``spin_fit.<field>`` and
   ``sdanc.<field>``.

The tunable tables are handed on raw (their own stages check them with
``settings.override``); the controller keys are checked here, every one by type and range.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from ..errors import UsageError
from ..params import RPM, ControllerParams
from ..scenario import (
    FAULT_KEYS,
    ONBOARD_LOAD_KEY,
    SCHEMA,
    deep_update,
    loads_toml,
    onboard_params,
    parse_set,
    read_toml,
)
from ..scenario_schema import check_value
from ..settings import override
from ..telemetry.contract import grid
from ..telemetry.recording import Recording
from .estimator_settings import WorkerSettings

MAX_LOAD_DECIMALS = 6
"""Most decimals tried when recovering a load's rpm value from the wire grid (a grid cell of
1e-5 rad/s is about 1e-4 rpm wide: five decimals always land in it, six is a margin)."""
V1_SCENARIO_KEY = "scenario"
"""Metadata key under which a v1 recording carries its whole (truth-bearing) scenario."""
TUNABLE_TABLES = ("detectors", "smoother", "spin_fit", "worker", "sdanc")
"""Top-level tables of tunables that configure passes on to the stages that own them."""
ESTIMATOR_TABLES = ("smoother", "spin_fit", "worker")
"""The tunable tables of the estimate stage."""
V1_FILL: dict[str, tuple[tuple[str, str], ...]] = {
    "acc_resolution_mps": (("sensors", "acc_resolution_mps"),),
    "acc_counter_bits": (("sensors", "acc_counter_bits"),),
    "mass_kg": (("spacecraft", "mass_kg"),),
    "axial_lever_m": (("actuators", "axial_lever_m"),),
    "axial_torque_nm": (("actuators", "axial_thrust_n"), ("actuators", "axial_lever_m")),
    "spin_torque_nm": (("actuators", "spin_thrust_n"), ("actuators", "spin_lever_m")),
    "initial_spin_rpm": (("initial", "spin_rpm"),),
}
"""Controller keys a v1 document lacks, and the v1 keys the rerun took them from: v1 had no
onboard copies of these and fed the controller the true nominal values."""


@dataclass(frozen=True)
class ReplayConfig:
    """What the replay stages are configured with.

    controller: the onboard parameter load the rerun uses, SI.
    detectors: raw ``detectors.<detector>.<field>`` overrides (the detect stage checks them).
    estimators: raw overrides per estimator, ``{"smoother": {...}, "spin_fit": {...}}``.
    sdanc: raw ``sdanc.<field>`` overrides of the onboard tunables (the rerun checks them).
    metadata: the recording's metadata fit to show (a v1 scenario replaced by its onboard part).
    notes: one line per thing a person should know (an unreadable load in the recording ...).
    """

    controller: ControllerParams
    detectors: dict[str, Any]
    estimators: dict[str, dict[str, Any]]
    sdanc: dict[str, Any]
    metadata: dict[str, str]
    notes: tuple[str, ...] = ()


def configure(recording: Recording, params_file: Path | None,
              overrides: Sequence[str]) -> ReplayConfig:
    """The replay's configuration from the recording, a ``--params`` file and ``--set``.

    Raises UsageError (one line naming the file or key) for an unreadable parameter file, an
    unknown key or a value of the wrong type or out of range.
    """
    notes: list[str] = []
    load, metadata = _recording_load(recording, notes)
    tables: dict[str, Any] = {name: {} for name in TUNABLE_TABLES}
    if params_file is not None:
        doc = read_toml(params_file, "parameter file")
        _check_top_level(doc, f"{params_file}")
        deep_update(load, onboard_part(doc, str(params_file)))
        for name in TUNABLE_TABLES:
            deep_update(tables[name], _table(doc, name, f"{params_file}: [{name}]"))
    given = parse_set(overrides)
    for name in given:
        if name != "controller" and name not in TUNABLE_TABLES:
            raise UsageError(_not_onboard(name, given[name]))
    deep_update(load, _table(given, "controller", "--set controller"))
    for name in TUNABLE_TABLES:
        deep_update(tables[name], _table(given, name, f"--set {name}"))
    controller = onboard_params(load, _default_spin_rpm(recording))
    return ReplayConfig(controller, tables["detectors"],
                        {name: tables[name] for name in ESTIMATOR_TABLES}, tables["sdanc"],
                        metadata, tuple(notes))


def worker_settings(params_file: Path | None, overrides: Sequence[str]) -> WorkerSettings:
    """The ``[worker]`` settings of a ``--params`` file and ``--set worker.*``, read before the
    recording is (they decide how it is decoded); UsageError as ``configure``."""
    values: dict[str, Any] = {}
    if params_file is not None:
        doc = read_toml(params_file, "parameter file")
        deep_update(values, _table(doc, "worker", f"{params_file}: [worker]"))
    deep_update(values, _table(parse_set(overrides), "worker", "--set worker"))
    return override(WorkerSettings(), values, "worker")


def onboard_part(doc: Mapping[str, Any], where: str) -> dict[str, Any]:
    """The onboard parameter load of a scenario-format document: its ``[controller]`` table.

    A key the table lacks that v1 fed from the truth sections (``V1_FILL``) is taken from them
    when the document has them (a v1 recording's scenario, an old scenario file); with
    ``actuators.thrusters_enabled = false`` the spin-down is held off, as the simulator did.
    Values of the truth sections used are checked by the scenario schema.
    """
    load = dict(_table(doc, "controller", f"{where}: [controller]"))
    for key, sources in V1_FILL.items():
        if key in load:
            continue
        values = [_v1_value(doc, section, name, where) for section, name in sources]
        if any(v is None for v in values):
            continue
        if key == "axial_torque_nm":
            load[key] = values[0] * values[1]
        elif key == "spin_torque_nm":
            load[key] = 2.0 * values[0] * values[1]
        else:
            load[key] = values[0]
    if _v1_value(doc, "actuators", "thrusters_enabled", where) is False:
        load["spin_down"] = False
    return load


def _v1_value(doc: Mapping[str, Any], section: str, name: str, where: str) -> Any:
    table = doc.get(section)
    if not isinstance(table, Mapping) or name not in table:
        return None
    try:
        return check_value(f"{section}.{name}", SCHEMA[section][name], table[name])
    except UsageError as exc:
        raise UsageError(f"{where}: {exc}") from None


def _recording_load(recording: Recording,
                    notes: list[str]) -> tuple[dict[str, Any], dict[str, str]]:
    """The recording's onboard load (checked; an unusable one is noted and dropped) and its
    metadata fit to show."""
    meta = dict(recording.metadata)
    key = ONBOARD_LOAD_KEY if ONBOARD_LOAD_KEY in meta else V1_SCENARIO_KEY
    text = meta.pop(V1_SCENARIO_KEY, None) if key == V1_SCENARIO_KEY else meta.get(key)
    if text is None:
        return {}, meta
    try:
        load = onboard_part(loads_toml(text, f"metadata '{key}'"), f"metadata '{key}'")
        onboard_params(load, _default_spin_rpm(recording))  # checks every key
    except UsageError as exc:
        notes.append(f"the recording's onboard parameter load is unusable ({exc}); "
                     "rerun with the reference configuration")
        meta.pop(key, None)
        return {}, meta
    if key == V1_SCENARIO_KEY:
        meta[ONBOARD_LOAD_KEY] = tomli_w.dumps({"controller": load})
        notes.append("v1 recording: the onboard part of its scenario is used")
    return load, meta


def _default_spin_rpm(recording: Recording) -> float:
    """The initial spin estimate when no load gives one (a CAN log): the first telemetered
    onboard estimate (where the onboard software started from), else the scenario default
    initial spin.

    The wire carries that estimate on its grid (1e-5 rad/s): 60 rpm arrives as 6.28319 rad/s,
    60.00003 rpm, and a rerun started there rounds one grid step off the onboard on some cycles.
    The load states the rate in decimal rpm, so the shortest decimal rpm that the wire puts on
    the same grid value is taken (60 rpm exactly).
    """
    spin = recording.columns.fields["housekeeping"]["spin_rate_hat"]
    if not len(spin):
        return SCHEMA["initial"]["spin_rpm"].default
    telemetered = abs(float(spin[0]))
    rpm = telemetered / RPM
    for digits in range(MAX_LOAD_DECIMALS + 1):
        candidate = round(rpm, digits)
        if float(grid("housekeeping", "spin_rate_hat", np.array(candidate * RPM))) == telemetered:
            return candidate
    return rpm


def _table(doc: Mapping[str, Any], name: str, where: str) -> dict[str, Any]:
    value = doc.get(name, {})
    if not isinstance(value, Mapping):
        raise UsageError(f"{where}: expected a table of keys, got a value")
    return dict(value)


def _check_top_level(doc: Mapping[str, Any], where: str) -> None:
    known = set(SCHEMA) | {"faults"} | set(TUNABLE_TABLES)
    unknown = [k for k in doc if k not in known]
    if unknown:
        raise UsageError(f"{where}: unknown key '{unknown[0]}'; a parameter file holds "
                         f"[controller] and the tables {', '.join(TUNABLE_TABLES)}")


def _not_onboard(name: str, value: Any) -> str:
    """Why ``--set name...`` is refused by replay, with the key to use instead."""
    if isinstance(value, Mapping):
        for key, sources in V1_FILL.items():
            for section, field in sources:
                if section == name and field in value:
                    return (f"--set {name}.{field}: the rerun uses the onboard parameter load; "
                            f"set controller.{key} instead")
        sub = next(iter(value), "")
        name = f"{name}.{sub}" if sub else name
    if name == "faults" or name in FAULT_KEYS:
        return f"--set {name}: faults are truth, which a replay never sees"
    return (f"--set {name}: not an onboard parameter; replay takes controller.*, "
            f"{'.*, '.join(TUNABLE_TABLES)}.*")
