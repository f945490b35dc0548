"""The anomaly detectors: one module per family, one signature, one registry of kinds.

Detection runs after the estimate: ``detection_view`` computes the analyses several detectors
share (``PassAnalysis``) and freezes them with the pass into a ``DetectionView``; then every
family's ``detect(view) -> list[Anomaly]`` reads it (``run_detectors``). Which family raises
which kind, at which severity and with which config: ``registry.REGISTRY``. Thresholds:
``config.DetectorConfigs``, set with ``--set detectors.<family>.<field>=value``.
"""

from __future__ import annotations

from collections.abc import Callable

from ..events import Anomaly
from . import (
    accelerometer,
    dissipation,
    divergence,
    mismatch,
    nutation,
    spin_down,
    sun,
    telemetry,
    thrusters,
    zero_crossing,
)
from .analysis import PassAnalysis, analyse
from .config import DetectorConfigs, detector_configs
from .registry import REGISTRY, KindInfo
from .view import DetectionView, detection_view

Detector = Callable[[DetectionView], list[Anomaly]]

FAMILIES: dict[str, Detector] = {
    "telemetry": telemetry.detect,
    "zero_crossing": zero_crossing.detect,
    "dissipation": dissipation.detect,
    "accelerometer": accelerometer.detect,
    "sun": sun.detect,
    "thrusters": thrusters.detect,
    "spin_down": spin_down.detect,
    "nutation": nutation.detect,
    "divergence": divergence.detect,
    "mismatch": mismatch.detect,
}
"""Detector family (its config's name in ``DetectorConfigs``) -> its ``detect``."""


def run_detectors(view: DetectionView) -> list[Anomaly]:
    """Every detector family on one pass, events ordered by start time (then kind)."""
    found: list[Anomaly] = []
    for detect in FAMILIES.values():
        found.extend(detect(view))
    return sorted(found, key=lambda a: (a.t_start, a.kind))


__all__ = [
    "FAMILIES", "REGISTRY", "DetectionView", "Detector", "DetectorConfigs", "KindInfo",
    "PassAnalysis", "analyse", "detection_view", "detector_configs", "run_detectors",
]
