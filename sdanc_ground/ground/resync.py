"""Where the rerun restarts from the telemetered onboard state, and how long it resettles.

A discontinuity that leaves the rerun without data (a telemetry gap: cycles it steps on
interpolated counts; a clock step: a cycle of the wrong length) makes it lose the onboard
state. ``resync_plan`` picks, for each, the first cycle after it with telemetered housekeeping
(the rerun restarts there), or says that there is none (the rerun cannot be resynchronised).
``resettling`` marks, once the rerun ran, the cycles from the discontinuity until the rerun
matches the onboard again; onboard/ground comparisons are suspended over them.
Where the recording carries onboard state snapshots (``sdanc_state``, schema 1.1.0),
``exact_restarts`` moves each window's restart to the first complete snapshot after its
discontinuity: the rerun continues from it bit for bit, and the window ends there.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..sdanc.snapshot import snapshot_length
from ..sdanc.tunables import SdancTunables
from ..telemetry.timeline import Discontinuity
from .cycles import PassCycles
from .estimator_settings import ResyncSettings

RESYNC_KINDS = ("telemetry_gap", "clock_jump")
"""Discontinuities after which the rerun was not fed what the onboard SDANC saw."""


@dataclass(frozen=True)
class ResyncWindow:
    """One discontinuity seen by the rerun: the cycle where it lost the onboard state
    (``start``), the cycle it restarted from (``resync``, None when it could not), and the
    first cycle it matched again (``end``, set by ``resettling``; the pass length if never).
    exact: the restart is from an onboard state snapshot (the window ends at it)."""

    cause: Discontinuity
    start: int
    resync: int | None
    end: int | None = None
    exact: bool = False


def resync_plan(cycles: PassCycles, settings: ResyncSettings) -> list[ResyncWindow]:
    """A window per discontinuity of ``RESYNC_KINDS``, with the cycle to restart from."""
    have = np.isfinite(cycles.onboard.spin_rate_hat) & ~cycles.filled
    ok = np.flatnonzero(have)
    limit = int(round(settings.search_s * 1000 / cycles.cycle_ms))
    out = []
    for ev in cycles.events:
        if ev.kind not in RESYNC_KINDS or ev.cycle >= cycles.n:
            continue
        start = ev.cycle - ev.cycles_missing
        j = int(np.searchsorted(ok, ev.cycle))
        resync = int(ok[j]) if j < len(ok) and ok[j] - ev.cycle <= limit else None
        out.append(ResyncWindow(ev, start, resync))
    return out


def exact_restarts(cycles: PassCycles, windows: list[ResyncWindow], tunables: SdancTunables,
                   settings: ResyncSettings) -> list[ResyncWindow]:
    """``windows`` with the restart moved to the first complete onboard snapshot at or after
    each discontinuity's cycle (within ``settings.snapshot_search_s`` and before the next
    window), the window then exact and ending there; the others unchanged. Snapshots of another
    layout than ``tunables`` make (a what-if rerun with another common-mode window) are not
    used."""
    n_values = snapshot_length(tunables.acc_disagree_window)
    at = np.array([k for k, v in cycles.snapshots
                   if len(v) == n_values and not cycles.filled[k]], dtype=np.int64)
    limit = int(round(settings.snapshot_search_s * 1000 / cycles.cycle_ms))
    starts = sorted(w.cause.cycle for w in windows)
    out = []
    for w in windows:
        later = [s for s in starts if s > w.cause.cycle]
        stop = min([cycles.n, w.cause.cycle + limit + 1] + later[:1])
        j = int(np.searchsorted(at, w.cause.cycle))
        if j < len(at) and at[j] < stop:
            k = int(at[j])
            out.append(replace(w, resync=k, end=k, exact=True))
        else:
            out.append(w)
    return out


def command_differs(cycles: PassCycles, axial_on_ms: np.ndarray, axial_thruster: np.ndarray,
                    spin_on: np.ndarray) -> np.ndarray:
    """Per cycle with housekeeping: the rerun's axial or spin-thruster command (given) differs
    from the telemetered one."""
    have = np.isfinite(cycles.onboard.spin_rate_hat) & ~cycles.filled
    axial = (axial_on_ms != cycles.axial_on_ms) | (
        (axial_thruster != cycles.axial_thruster) & (cycles.axial_on_ms > 0))
    return have & (axial | (spin_on != cycles.spin_on))


def restart_again(cycles: PassCycles, differs: np.ndarray, windows: list[ResyncWindow],
                  settings: ResyncSettings) -> list[ResyncWindow]:
    """After each resynchronised window (``end`` set by ``resettling``), the first cycle within
    ``again_s`` of its restart and before the next window where the commands differ
    (``differs``): a window restarting the rerun there, for the same discontinuity."""
    limit = int(round(settings.again_s * 1000 / cycles.cycle_ms))
    starts = sorted(max(w.start, 0) for w in windows)
    out = []
    for w in windows:
        if w.resync is None or w.end is None:
            continue
        nxt = [s for s in starts if s > w.resync]
        stop = min([cycles.n, w.resync + limit] + nxt[:1])
        k = np.flatnonzero(differs[w.end:stop])
        if k.size:
            at = w.end + int(k[0])
            out.append(ResyncWindow(w.cause, at, at))
    return out


def resettling(cycles: PassCycles, spin: np.ndarray, omega_x: np.ndarray,
               axial_on_ms: np.ndarray, axial_thruster: np.ndarray, windows: list[ResyncWindow],
               settings: ResyncSettings) -> tuple[np.ndarray,
                                                                    list[ResyncWindow]]:
    """Per cycle: the rerun is resettling (from a window's start until it matches again), and
    the windows with their ``end`` set. ``spin``, ``omega_x`` (rad/s) and the axial command are
    the rerun's."""
    n = cycles.n
    ob = cycles.onboard
    spin_ok = (np.abs(spin - ob.spin_rate_hat) <= settings.spin_match_rad_s) & (
        np.abs(omega_x - ob.omega_x_hat) <= settings.rate_match_rad_s)
    cmd_ok = (axial_on_ms == cycles.axial_on_ms) & (
        (axial_thruster == cycles.axial_thruster) | (cycles.axial_on_ms == 0))
    match = spin_ok & cmd_ok & ~cycles.filled
    hold = max(1, int(round(settings.hold_s * 1000 / cycles.cycle_ms)))
    # run[k]: consecutive matching cycles from k on
    run = np.zeros(n + 1, dtype=np.int64)
    for k in range(n - 1, -1, -1):
        run[k] = run[k + 1] + 1 if match[k] else 0
    state = np.zeros(n, dtype=bool)
    out = []
    for w in windows:
        begin = w.resync if w.resync is not None else n
        good = np.flatnonzero(run[begin:n] >= min(hold, n - begin))
        end = begin + int(good[0]) if good.size and w.resync is not None else n
        state[max(w.start, 0):end] = True
        out.append(ResyncWindow(w.cause, w.start, w.resync, end))
    return state, out
