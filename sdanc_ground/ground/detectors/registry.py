"""The one table of anomaly kinds: which detector family raises each, at which severity, with
which config.

A family is a module of this package with ``detect(view) -> list[Anomaly]``; its name is also
its config's name in ``DetectorConfigs`` and in ``--set detectors.<family>.<field>``. The
severity is the one the kind is raised at; an event that a telemetry gap explains (the rerun or
the pulses lost with the data) is raised at ``info`` instead.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ...settings import describe
from .config import (
    AccelerometerConfig,
    DetectorConfigs,
    DissipationConfig,
    DivergenceConfig,
    MismatchConfig,
    NutationConfig,
    SpinDownConfig,
    SunConfig,
    TelemetryConfig,
    ThrustersConfig,
    ZeroCrossingConfig,
)


@dataclass(frozen=True)
class KindInfo:
    """One anomaly kind: its detector family, severity, config class and a one-line meaning."""

    family: str
    severity: str
    config: type
    what: str


REGISTRY: dict[str, KindInfo] = {
    "telemetry_gap": KindInfo("telemetry", "warning", TelemetryConfig,
                              "control cycles missing from the recording"),
    "sequence_jump": KindInfo("telemetry", "warning", TelemetryConfig,
                              "a frame sequence counter jumped, went back or repeated"),
    "clock_jump": KindInfo("telemetry", "warning", TelemetryConfig,
                           "the spacecraft clock stepped off its cycle"),
    "missed_zero_crossing": KindInfo("zero_crossing", "warning", ZeroCrossingConfig,
                                     "no zero crossing of omega_x where one was due"),
    "dissipation_over_limit": KindInfo("dissipation", "critical", DissipationConfig,
                                       "dissipated power at the reference nutation over the "
                                       "stability limit"),
    "acc_failure": KindInfo("accelerometer", "critical", AccelerometerConfig,
                            "an accelerometer dead, stuck or biased"),
    "acc_misalignment": KindInfo("accelerometer", "info", AccelerometerConfig,
                                 "misalignment differs from the onboard value (estimate and "
                                 "sigma)"),
    "sun_sensor_dropout": KindInfo("sun", "warning", SunConfig, "sun pulses missing"),
    "spurious_sun_pulse": KindInfo("sun", "warning", SunConfig,
                                   "a sun pulse where none was due"),
    "thruster_min_on_time": KindInfo("thrusters", "warning", ThrustersConfig,
                                     "an axial command below the minimum on-time"),
    "thruster_anomaly": KindInfo("thrusters", "critical", ThrustersConfig,
                                 "firings without their commanded effect, or of the wrong sign"),
    "spin_down_termination": KindInfo("spin_down", "warning", SpinDownConfig,
                                      "the spin-down ended off its target"),
    "nutation_not_converging": KindInfo("nutation", "critical", NutationConfig,
                                        "the nutation above the deadband and not coming down"),
    "estimator_divergence": KindInfo("divergence", "warning", DivergenceConfig,
                                     "TRE innovations beyond their expected spread, rising"),
    "onboard_ground_mismatch": KindInfo("mismatch", "warning", MismatchConfig,
                                        "the rerun's commands or estimates differ from the "
                                        "onboard ones"),
}


def severity(kind: str) -> str:
    """The severity ``kind`` is raised at (``info`` instead when a telemetry gap explains it)."""
    return REGISTRY[kind].severity


def catalogue() -> dict[str, Any]:
    """JSON-ready listing of every kind and every detector's settings (``sdanc-ground
    detectors``): ``kinds`` (kind, detector, severity, what) and ``detectors`` (name -> kinds and
    fields with key, default, type, unit, range and reason)."""
    kinds = [{"kind": k, "detector": i.family, "severity": i.severity, "what": i.what}
             for k, i in REGISTRY.items()]
    detectors = {}
    for f in dataclasses.fields(DetectorConfigs):
        fields = [{"key": f"detectors.{f.name}.{s.name}", "default": s.default, "type": s.kind,
                   "unit": s.unit, "lo": s.lo, "hi": s.hi, "reason": s.reason}
                  for s in describe(type(f.default))]
        detectors[f.name] = {"kinds": [k for k, i in REGISTRY.items() if i.family == f.name],
                             "fields": fields}
    return {"kinds": kinds, "detectors": detectors}
