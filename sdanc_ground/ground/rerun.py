"""Rerun the onboard SDANC on the decoded cycles (DESIGN.md principle 1).

The same ``Sdanc`` class that flew in the simulator steps through the recorded cycles, so on a
full-rate recording it reproduces the onboard commands and estimates exactly; any difference is
an ``onboard_ground_mismatch``. With other ``ControllerParams`` (``--params`` / ``--set``) the
rerun answers what-if questions.

After cycles it could not be fed (a telemetry gap, a clock step), the rerun restarts from the
telemetered onboard state (``Sdanc.resync``) at the given resync cycles; ``resync_state`` builds
that state from the housekeeping and command frames of one cycle.
"""

from __future__ import annotations

from array import array
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import numpy as np

from ..params import ControllerParams
from ..sdanc.controller import Sdanc, output_row
from ..sdanc.interfaces import CycleOutput
from ..sdanc.tunables import SdancTunables
from .cycles import PassCycles


@dataclass(frozen=True)
class RerunTrack:
    """The rerun SDANC's outputs and debug record, one element per control cycle (SI).

    omega_x, omega_y: TRE transverse rates, rad/s; spin_rate: SRE spin rate, rad/s; alpha_z:
    SRE spin acceleration, rad/s^2; misalignment: the accelerometer misalignment estimate, rad;
    deadband_rad: the NCL deadband, rad; mode: the mode bits; axial_thruster (0, 1, 2) and
    axial_on_ms: the axial command; spin_thrusters_on: bool; zcd_count, sun_count: the event
    counters; innovation: the TRE residual y - (x1 + x3), rad/s; acc_source: 0 both
    accelerometers, 1 or 2 the one ACC READ trusted; filled: the cycle was not in the recording.
    """

    omega_x: np.ndarray
    omega_y: np.ndarray
    spin_rate: np.ndarray
    alpha_z: np.ndarray
    misalignment: np.ndarray
    deadband_rad: np.ndarray
    mode: np.ndarray
    axial_thruster: np.ndarray
    axial_on_ms: np.ndarray
    spin_thrusters_on: np.ndarray
    zcd_count: np.ndarray
    sun_count: np.ndarray
    innovation: np.ndarray
    acc_source: np.ndarray
    filled: np.ndarray


RERUN_COLUMNS = tuple(f.name for f in fields(RerunTrack))[:-1]
"""The per-cycle values the controller gives (every field but ``filled``), in the order of
``controller.output_row``."""
_DTYPE = {"mode": np.int64, "axial_thruster": np.int64, "axial_on_ms": np.int64,
          "spin_thrusters_on": bool, "zcd_count": np.int64, "sun_count": np.int64,
          "acc_source": np.int64}
"""The integer and boolean columns (the rest are float64)."""


def resync_state(cycles: PassCycles, k: int) -> CycleOutput | None:
    """The onboard state telemetered for cycle ``k`` (None without housekeeping there)."""
    ob = cycles.onboard
    if not np.isfinite(ob.spin_rate_hat[k]):
        return None
    return CycleOutput(
        axial_thruster=int(cycles.axial_thruster[k]), axial_on_ms=int(cycles.axial_on_ms[k]),
        spin_thrusters_on=bool(cycles.spin_on[k]), omega_x_hat=float(ob.omega_x_hat[k]),
        omega_y_hat=float(ob.omega_y_hat[k]), spin_rate_hat=float(ob.spin_rate_hat[k]),
        alpha_z_hat=float(ob.alpha_z_hat[k]), misalignment_hat=float(ob.misalignment_hat[k]),
        deadband_rad=float(ob.deadband_mrad[k]) / 1000.0, mode=int(ob.mode[k]),
        zcd_count=int(ob.zcd_count[k]), sun_count=int(ob.sun_count[k]),
    )


def rerun(cycles: PassCycles, params: ControllerParams,
          tunables: SdancTunables = SdancTunables(), resync_at: tuple[int, ...] = (),
          restore_at: tuple[int, ...] = ()) -> RerunTrack:
    """Step the SDANC through every cycle, as the onboard software did; after stepping each
    cycle of ``resync_at`` (which must have housekeeping), restart from its telemetered state:
    that cycle's row is the telemetered state. After each cycle of ``restore_at`` (which must
    have a complete snapshot, ``cycles.snapshots``) continue exactly from the onboard state:
    that row and every later one equal the onboard's bit for bit (until the next discontinuity).
    A snapshot this controller cannot take (another tunables layout) raises ValueError."""
    table, _ = rerun_segment(cycles, params, tunables, resync_at, restore_at, 0, cycles.n)
    return track([table], cycles)


def rerun_segment(cycles: PassCycles, params: ControllerParams, tunables: SdancTunables,
                  resync_at: tuple[int, ...], restore_at: tuple[int, ...], start: int,
                  stop: int, state: tuple[float, ...] | None = None
                  ) -> tuple[np.ndarray, tuple[float, ...]]:
    """The rows of cycles ``start`` to ``stop`` (excluded) as ``rerun`` steps them, from a new
    controller (``start`` 0) or one restored from ``state`` (a ``Sdanc.snapshot`` taken after
    cycle ``start - 1``): a (stop - start, len(RERUN_COLUMNS)) float64 table, and the
    controller's snapshot after the last cycle. Restoring a snapshot is bit-identical to
    continuing, so a pass cut at a snapshot and stepped in segments gives ``rerun``'s rows."""
    controller = Sdanc(params, tunables=tunables)
    if state is not None:
        controller.restore(state, int(cycles.clock_ms[start - 1]))
    # the rows go flat into one growing buffer of doubles (every value fits a float64 exactly:
    # bools, counts, ms), a tenth of the cost of a list of tuples turned into an array
    values = array("d")
    extend = values.extend
    resync = set(resync_at)
    snapshots = dict(cycles.snapshots)
    restore = {k: snapshots[k] for k in restore_at}
    restarts = resync | restore.keys()
    step_row = controller.step_row
    for k, inp in enumerate(cycles.inputs(start=start, stop=stop), start):
        if k not in restarts:
            extend(step_row(inp))
            continue
        # the debug record is not built (a tenth of a cycle): the two values of it kept here
        # are the controller's own state after the step
        out, _ = controller.step(inp, debug=False)
        residual, source = controller.tre.residual, controller.acc.source
        if k in restore:
            controller.restore(restore[k], inp.sclk_ms)
            out = controller.output()
            residual, source = controller.tre.residual, controller.acc.source
        else:
            state_k = resync_state(cycles, k)
            if state_k is None:
                raise ValueError(f"resync at cycle {k}, which has no housekeeping")
            controller.resync(state_k)
            out = replace(state_k, deadband_rad=controller.ncl.db)
        extend(output_row(out, residual, source))
    table = np.frombuffer(values, dtype=np.float64).reshape(-1, len(RERUN_COLUMNS))
    return table, () if controller.t0_ms is None else controller.snapshot()


def track(tables: Sequence[np.ndarray], cycles: PassCycles) -> RerunTrack:
    """The RerunTrack of ``rerun_segment`` tables, in pass order, joined over the whole pass:
    each column made once in its own type and filled part by part (a joined copy of the tables
    first, then the columns from it, held the track three times at once: about 580 MB at 24 h,
    as computed from its 14 columns of doubles)."""
    n = sum(len(t) for t in tables)
    arrays = {name: np.empty(n, dtype=_DTYPE.get(name, np.float64)) for name in RERUN_COLUMNS}
    at = 0
    for table in tables:
        for j, name in enumerate(RERUN_COLUMNS):
            arrays[name][at:at + len(table)] = table[:, j]  # as astype: truncating, nonzero
        at += len(table)
    return RerunTrack(**arrays, filled=np.asarray(cycles.filled))
