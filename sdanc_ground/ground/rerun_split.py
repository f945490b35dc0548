"""The rerun cut into segments at the onboard snapshots, stepped on several cores at once.

A complete ``sdanc_state`` snapshot (schema 1.1.0) is the onboard controller's whole state
after its cycle. Where the rerun reproduces the onboard (the nominal case: same parameters,
same inputs), its own state after that cycle is the snapshot, bit for bit, and a controller
restored from it continues exactly as the rerun would have (``Sdanc.restore``). So the pass is
cut at snapshots, each segment after the first starts from its snapshot in its own forked worker,
and the joins are checked afterwards: each segment's end state must equal the snapshot the next
one started from. Where it does not (a what-if ``--set sdanc.*``, an onboard fault, a clock the
rerun steps differently), the rest of the pass is stepped again here from the segment's own end
state. The result is therefore ``rerun``'s, row for row, on any machine; the split only buys time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..parallel import ahead, usable_cores
from ..params import ControllerParams
from ..sdanc.tunables import SdancTunables
from .cycles import PassCycles
from .rerun import RerunTrack, rerun_segment, track


@dataclass(frozen=True)
class RerunPlan:
    """What one rerun steps: the restarts (``rerun``'s ``resync_at``, ``restore_at``), and the
    cycles after which a segment starts from the onboard snapshot (``cuts``, ascending)."""

    resync_at: tuple[int, ...]
    restore_at: tuple[int, ...]
    cuts: tuple[int, ...]


def plan(cycles: PassCycles, resync_at: tuple[int, ...], restore_at: tuple[int, ...],
         parts: int) -> RerunPlan:
    """Cut the pass into up to ``parts`` segments of about equal length, each cut at the
    complete snapshot nearest the even division (never at a restart, nor the last cycle)."""
    restarts = set(resync_at) | set(restore_at)
    candidates = np.array(sorted(k for k, _ in cycles.snapshots
                                 if k not in restarts and 0 <= k < cycles.n - 1), dtype=np.int64)
    cuts: list[int] = []
    if parts > 1 and len(candidates):
        for j in range(1, parts):
            k = int(candidates[np.argmin(np.abs(candidates - j * cycles.n / parts))])
            if k not in cuts:
                cuts.append(k)
    return RerunPlan(tuple(resync_at), tuple(restore_at), tuple(sorted(cuts)))


def same_state(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """Two snapshots bit for bit (NaN marks an absent value in both; -0.0 is not 0.0)."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return x.shape == y.shape and bool(np.array_equal(x.view(np.uint64), y.view(np.uint64)) or
                                       np.all((np.isnan(x) & np.isnan(y)) |
                                              ((x == y) & (np.signbit(x) == np.signbit(y)))))


def start(cycles: PassCycles, params: ControllerParams, tunables: SdancTunables,
          rerun_plan: RerunPlan, timeout_s: float) -> Callable[[], tuple[RerunTrack, float]]:
    """Start the rerun of ``rerun_plan``: every segment in a forked worker (the first too when
    the pass is cut, so the caller's core is free for other work meanwhile; an uncut pass runs
    in one worker). Returns the function that waits for it: the RerunTrack and the rerun's wall
    time (s). Where workers cannot be forked, that function steps the pass itself."""
    t0 = time.perf_counter()
    bounds = [0, *(k + 1 for k in rerun_plan.cuts), cycles.n]
    snapshots = dict(cycles.snapshots)
    args = [(cycles, params, tunables, rerun_plan.resync_at, rerun_plan.restore_at, lo, hi,
             None if j == 0 else snapshots[bounds[j] - 1])
            for j, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:], strict=True))]
    per_segment_s = timeout_s / max(len(args), 1) + math.sqrt(timeout_s)
    jobs = [ahead(rerun_segment, *a, timeout_s=per_segment_s) for a in args]

    def result() -> tuple[RerunTrack, float]:
        tables: list[np.ndarray] = []
        end: tuple[float, ...] | None = None
        try:
            for j, (a, job) in enumerate(zip(args, jobs, strict=True)):
                jobs[j] = None  # collected (or stepped here) from now on
                try:
                    table, state = job.result()
                except ValueError:  # a snapshot that does not restore (damaged): no segment
                    if not j:
                        raise
                    table, state = np.empty((0, 0)), ()
                if j and not (len(table) and same_state(end, a[-1])):
                    # the rerun left the onboard before this cut: step the rest on from its
                    # own state
                    table, _ = rerun_segment(*a[:5], a[5], cycles.n, end)
                    tables.append(table)
                    break
                tables.append(table)
                end = state
        finally:  # the segments after a failed join (or an error) are not wanted
            for job in jobs:
                if job is not None:
                    job.cancel()
        return track(tables, cycles), time.perf_counter() - t0

    return result


def parts_for(cycles: PassCycles, min_segment_s: float) -> int:
    """How many segments to cut a pass into: one per usable core, each at least
    ``min_segment_s`` long (forking and joining cost more than a short segment saves)."""
    duration_s = cycles.n * cycles.cycle_ms / 1000.0
    return max(1, min(usable_cores(), int(duration_s // max(min_segment_s, 1e-9))))
