"""The estimate stage: the SDANC rerun and the ground best estimate of a pass.

This stage owns every choice that links the two: the smoother's prior spin, the worker process
that runs the rerun beside the smoother, and the second smoothing on the accelerometer the rerun
trusted after a failure. Nothing later in the pipeline goes back to it.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from ..memory import map_large_blocks
from ..parallel import ahead
from ..params import ControllerParams
from . import rerun_split
from .best_estimate import BestEstimate, best_estimate, measurement
from .cycles import PassCycles
from .estimator_settings import EstimatorSettings
from .rerun import RerunTrack
from .resync import (
    ResyncWindow,
    command_differs,
    exact_restarts,
    resettling,
    restart_again,
    resync_plan,
)


@dataclass(frozen=True)
class Estimates:
    """What the estimate stage gives the detectors and the products.

    y: the TRE measurement V/k_m per cycle, rad/s (on the accelerometers the rerun trusted);
    common_mode: (V1 + V2)/2 per cycle, m/s; rerun_s, smoothing_s: wall time of each, s.
    resettling: (n,) bool, the rerun lost the onboard state and has not matched it again
    (onboard/ground comparisons are suspended there); resyncs: one window per discontinuity.
    """

    rerun: RerunTrack
    best: BestEstimate
    y: np.ndarray
    common_mode: np.ndarray
    rerun_s: float
    smoothing_s: float
    resettling: np.ndarray
    resyncs: tuple[ResyncWindow, ...]


def estimate(cycles: PassCycles, params: ControllerParams,
             settings: EstimatorSettings = EstimatorSettings()) -> Estimates:
    """Rerun the SDANC and smooth the pass.

    The smoother's prior is the telemetered onboard spin where housekeeping covers more than
    half of the pass, else the rerun's; the choice does not depend on the machine. With the
    telemetered prior the two are independent, so on two cores the rerun runs in forked
    workers beside the smoother (itself in a worker, so that this process never loads numba),
    one rerun segment a core on a long pass (``rerun_split``: cut at onboard snapshots, the
    joins checked, the result ``rerun``'s; a worker dies with this process, and one that stalls
    past ``settings.worker`` is killed and its job done here, with the same result).
    Where the rerun fell back to one accelerometer the pass is smoothed again on what it
    trusted. After each gap or clock step the rerun restarts from the telemetered state
    (``resync.resync_plan``) and is resettling until it matches again; where the recording
    has an onboard state snapshot after the discontinuity (schema 1.1.0), the rerun continues
    from the first one exactly and the window ends there (``resync.exact_restarts``).
    """
    resync = settings.resync
    planned = exact_restarts(cycles, resync_plan(cycles, resync), settings.sdanc, resync)
    exact = [w for w in planned if w.exact]
    snap_at = tuple(sorted(w.resync for w in exact))
    plan = [w for w in planned if not w.exact]
    # a gap always loses the state; the rerun runs on the continuous clock, so after a clock
    # step it restarts only where it no longer matches the onboard (the onboard saw the step)
    at = tuple(w.resync for w in plan if w.resync is not None and w.cause.kind != "clock_jump")
    steps = [w for w in plan if w.resync is not None and w.cause.kind == "clock_jump"]
    y, common = measurement(cycles, params)
    onboard_spin = cycles.onboard.spin_rate_hat
    have = np.isfinite(onboard_spin)
    telemetered = have.mean() > 0.5

    def smoothed(prior: np.ndarray, y_: np.ndarray) -> tuple[BestEstimate, float]:
        t0 = time.perf_counter()
        best = best_estimate(cycles, prior, params, y_, settings.smoother, settings.spin_fit)
        return best, time.perf_counter() - t0

    here = os.getpid()

    def smoothed_apart(prior: np.ndarray, y_: np.ndarray) -> tuple[BestEstimate, float]:
        if os.getpid() != here:  # in the worker (not rerun here after a stall): its per-cycle
            # temporaries (MBs each on a long pass) are mapped, so those of one round are gone
            # before the next round's (its peak: one round, not all)
            map_large_blocks(settings.worker.mapped_block_bytes)
        return smoothed(prior, y_)

    def smooth_from(prior: np.ndarray, y_: np.ndarray) -> tuple[BestEstimate, float]:
        """The best estimate, smoothed in a worker: this process then never loads numba (100 MB
        of memory; the smoother is compiled on long passes) and only waits meanwhile."""
        return ahead(smoothed_apart, prior, y_, timeout_s=timeout_s).result()

    timeout_s = settings.worker.floor_s + settings.worker.per_cycle_s * cycles.n
    parts = rerun_split.parts_for(cycles, settings.worker.rerun_segment_min_s)

    def start_rerun(resync_at: tuple[int, ...]):
        """The rerun with these restarts, started in workers (``rerun_split``)."""
        return rerun_split.start(cycles, params, settings.sdanc,
                                 rerun_split.plan(cycles, resync_at, snap_at, parts), timeout_s)

    pending = start_rerun(at)
    if telemetered:  # the smoother does not wait for the rerun
        best, smoothing_s = smooth_from(
            np.interp(cycles.t, cycles.t[have], onboard_spin[have]), y)
        track, rerun_s = pending()
    else:
        track, rerun_s = pending()
        best, smoothing_s = smooth_from(track.spin_rate, y)
    if steps:
        _, checked = resettling(cycles, track.spin_rate, track.omega_x, track.axial_on_ms,
                                track.axial_thruster, steps, resync)
        lost = tuple(w.resync for w in checked if w.end is not None and w.end > w.resync)
        if lost:
            track, again_s = start_rerun(tuple(sorted(at + lost)))()
            rerun_s += again_s
        plan = [w for w in plan if w.cause.kind != "clock_jump" or w.resync in lost]
    for _ in range(resync.again_max):
        # schema-1.0.0 housekeeping lacks internal estimator state: where the commands differ
        # again soon after a restart, restart there too
        _, checked = resettling(cycles, track.spin_rate, track.omega_x, track.axial_on_ms,
                                track.axial_thruster, plan, resync)
        differs = command_differs(cycles, track.axial_on_ms, track.axial_thruster,
                                  track.spin_thrusters_on)
        again = restart_again(cycles, differs, checked, resync)
        if not again:
            break
        plan = sorted(plan + again, key=lambda w: w.start)
        at = tuple(sorted({w.resync for w in plan if w.resync is not None}))
        track, again_s = start_rerun(at)()
        rerun_s += again_s
    if np.any(track.acc_source != 0):
        y, common = measurement(cycles, params, track.acc_source)
        best, again_s = smooth_from(track.spin_rate, y)
        smoothing_s += again_s
    state, windows = resettling(cycles, track.spin_rate, track.omega_x, track.axial_on_ms,
                                track.axial_thruster, plan, resync)
    for w in exact:
        state[max(w.start, 0):w.resync] = True
    windows = sorted(windows + exact, key=lambda w: w.start)
    return Estimates(track, best, y, common, rerun_s, smoothing_s, state, tuple(windows))
