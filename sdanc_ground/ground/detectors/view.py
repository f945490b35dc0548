"""``DetectionView``: everything a detector reads, frozen, built after the shared analyses."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...params import ControllerParams
from ...telemetry.report import DecodeReport
from ..best_estimate import BestEstimate
from ..cycles import PassCycles
from ..rerun import RerunTrack
from ..resync import ResyncWindow
from .analysis import PassAnalysis, analyse
from .config import DetectorConfigs

Grid = Callable[[str, np.ndarray], np.ndarray]
"""``grid(field, values)``: values put on the housekeeping grid of the wire contract."""


@dataclass(frozen=True)
class DetectionView:
    """One pass as the detectors see it (SI).

    ``rerun`` is the rerun SDANC per cycle, ``best`` the ground best estimate per cycle
    (omega_x, omega_y, spin_rate, nutation_rad, misalignment and their sigma_*), ``decode`` the
    decode report, ``y`` the TRE measurement V/k_m (rad/s), ``common_mode`` (V1 + V2)/2 (m/s),
    ``grid`` the housekeeping grid the onboard/ground comparison needs, ``configs`` the
    detector thresholds, ``analysis`` what several detectors share and ``resyncs`` one window
    per discontinuity after which the rerun lost the onboard state (where it restarted, and
    when it matched again).
    """

    cycles: PassCycles
    rerun: RerunTrack
    best: BestEstimate
    params: ControllerParams
    decode: DecodeReport
    y: np.ndarray
    common_mode: np.ndarray
    grid: Grid
    configs: DetectorConfigs
    analysis: PassAnalysis
    resyncs: tuple[ResyncWindow, ...] = ()

    @property
    def t(self) -> np.ndarray:
        """Time of each cycle since the first, s."""
        return self.cycles.t


def detection_view(cycles: PassCycles, rerun: RerunTrack, best: BestEstimate,
                   params: ControllerParams, decode: DecodeReport, y: np.ndarray,
                   common_mode: np.ndarray, grid: Grid, configs: DetectorConfigs,
                   resettling: np.ndarray | None = None,
                   resyncs: tuple[ResyncWindow, ...] = ()) -> DetectionView:
    """Run the shared analyses (``analyse``) and assemble the view the detectors read.
    ``resettling``: (n,) bool, the rerun lost the onboard state and has not matched it again
    (None: only inside the gaps)."""
    restarts = np.array([w.resync for w in resyncs if w.resync is not None], dtype=np.int64)
    return DetectionView(cycles, rerun, best, params, decode, y, common_mode, grid, configs,
                         analyse(cycles, rerun, best, params, y, configs, resettling, restarts),
                         resyncs)
