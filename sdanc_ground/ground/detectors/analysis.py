"""What several detectors share, computed once before detection into a frozen ``PassAnalysis``.

``analyse`` runs after the estimate and before any detector: the telemetry-gap mask, the
unwrapped counters, the transverse and axial momentum of the best estimate, the measured effect
of the firings (and the broken-thruster verdict), the impulse they really delivered, and the
dissipation windows that use it. Detectors only read it; nothing goes back to an earlier stage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...params import ControllerParams
from ...telemetry.contract import wire
from ..best_estimate import BestEstimate
from ..cycles import PassCycles
from ..events import runs
from ..rerun import RerunTrack
from .config import DetectorConfigs
from .firing import FiringEffect, broken_windows, effect_ratio_per_cycle, firing_effect
from .sink import DissipationWindows, dissipation_windows


@dataclass(frozen=True)
class PassAnalysis:
    """Shared per-pass analyses (n cycles; SI).

    suspended: (n,) bool, inside a telemetry gap or while the rerun resettles after a
    discontinuity (it lost the onboard state and has not matched it again): onboard/ground
    comparisons are suspended there. after_gap: (n,) bool, suspended or within
    ``telemetry.gap_settle_s`` after a gap.
    zcd_steps / onboard_zcd_steps: (n,) increments of the rerun's and the telemetered ZCD
    counters (unwrapped; NaN counts as no step). acc_steps: (n, 2) int increments of the two
    accelerometer counters (unwrapped). ht2: (n,) (N m s)^2, the best estimate's transverse
    momentum squared; hz: (n,) N m s, its axial momentum. firing: the measured effect of the
    axial firings per window; broken: per firing window, the thrusters clearly broken;
    effect_ratio: (n,) that ratio per cycle (1 where healthy); impulse: (n,) N m s, the axial
    impulse the firings delivered (commanded times effect_ratio); dissipation: the power
    windows computed with that impulse.
    """

    suspended: np.ndarray
    after_gap: np.ndarray
    zcd_steps: np.ndarray
    onboard_zcd_steps: np.ndarray
    acc_steps: np.ndarray
    ht2: np.ndarray
    hz: np.ndarray
    firing: FiringEffect
    broken: np.ndarray
    effect_ratio: np.ndarray
    impulse: np.ndarray
    dissipation: DissipationWindows


def counter_steps(counts: np.ndarray, bits: int) -> np.ndarray:
    """Increments of a wrapping counter of ``bits`` bits (NaN-safe: NaN steps count 0)."""
    c = np.nan_to_num(np.asarray(counts, dtype=float), nan=0.0)
    period = float(1 << bits)
    d = np.diff(c, prepend=c[:1])
    return np.mod(d + period / 2, period) - period / 2


def _wrap_bits(field: str) -> int:
    """The wrap width of a housekeeping counter, from the DBC."""
    rule = wire().rule("housekeeping", field)
    if rule.modulus is None:
        raise ValueError(f"housekeeping field {field!r} is not a wrapping counter")
    return rule.bits


def after_gap(t: np.ndarray, filled: np.ndarray, settle_s: float,
              suspended: np.ndarray | None = None) -> np.ndarray:
    """Per cycle: inside a telemetry gap, ``suspended``, or within ``settle_s`` (s) after a
    gap."""
    mask = filled.copy() if suspended is None else filled | suspended
    for i, j in runs(filled):
        mask[i: int(np.searchsorted(t, t[j - 1] + settle_s))] = True
    return mask


def analyse(cycles: PassCycles, rerun: RerunTrack, best: BestEstimate,
            params: ControllerParams, y: np.ndarray, configs: DetectorConfigs,
            resettling: np.ndarray | None = None,
            restarts: np.ndarray | None = None) -> PassAnalysis:
    """The shared analyses of one pass. ``y`` is the TRE measurement V/k_m (rad/s);
    ``resettling`` (n,) bool where the rerun resettles after a discontinuity (None: nowhere);
    ``restarts``: the cycles where the rerun restarted from the telemetered state (its event
    counters jump there to the onboard's: no crossing)."""
    suspended = cycles.filled.copy() if resettling is None else cycles.filled | resettling
    inertia = params.inertia
    wx = best.omega_x
    wy = best.omega_y
    spin = best.spin_rate
    ht2 = (inertia.ix * wx) ** 2 + (inertia.iy * wy) ** 2
    hz = inertia.iz * spin
    zcd_bits = _wrap_bits("zcd_count")
    period = 1 << params.acc_counter_bits
    d = np.diff(cycles.acc_raw, axis=0, prepend=cycles.acc_raw[:1])
    acc_steps = np.mod(d + period // 2, period) - period // 2
    eff = firing_effect(cycles, best.events_spin_rate, y, params, configs.thrusters)
    broken = broken_windows(eff, configs.thrusters)
    ratio = effect_ratio_per_cycle(cycles.t, eff, broken, configs.thrusters)
    # the impulse the firings actually delivered: the commanded one times the measured effect
    # ratio (a dead or swapped thruster must not read as dissipation)
    impulse = cycles.axial_impulse(params.axial_torque_nm) * ratio
    windows = dissipation_windows(cycles.t, cycles.filled, wx, wy, ht2, hz, impulse, inertia,
                                  configs.dissipation)
    zcd_steps = counter_steps(rerun.zcd_count, zcd_bits)
    if restarts is not None:
        zcd_steps[restarts] = 0
    return PassAnalysis(
        suspended=suspended,
        after_gap=after_gap(cycles.t, cycles.filled, configs.telemetry.gap_settle_s, suspended),
        zcd_steps=zcd_steps,
        onboard_zcd_steps=counter_steps(cycles.onboard.zcd_count, zcd_bits),
        acc_steps=acc_steps, ht2=ht2, hz=hz, firing=eff, broken=broken, effect_ratio=ratio,
        impulse=impulse, dissipation=windows,
    )
