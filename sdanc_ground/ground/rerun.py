"""Rerun the onboard SDANC on the decoded cycles (DESIGN.md principle 1).

The same ``Sdanc`` class that flew in the simulator steps through the recorded cycles, so on a
full-rate recording it reproduces the onboard commands and estimates exactly; any difference is
an ``onboard_ground_mismatch``. With other ``ControllerParams`` (``--params`` / ``--set``) the
rerun answers what-if questions.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..params import ControllerParams
from ..sdanc.controller import Sdanc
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
"""The per-cycle values the controller gives (every field but ``filled``)."""


def rerun(cycles: PassCycles, params: ControllerParams) -> RerunTrack:
    """Step the SDANC through every cycle, as the onboard software did."""
    controller = Sdanc(params)
    rows = []
    append = rows.append
    for inp in cycles.inputs():
        out = controller.step(inp)
        append((
            out.omega_x_hat, out.omega_y_hat, out.spin_rate_hat, out.alpha_z_hat,
            out.misalignment_hat, out.deadband_rad, out.mode, out.axial_thruster,
            out.axial_on_ms, out.spin_thrusters_on, out.zcd_count, out.sun_count,
            controller.last_debug.residual, controller.last_debug.acc_source,
        ))
    columns = list(zip(*rows, strict=True)) if rows else [()] * len(RERUN_COLUMNS)
    arrays = {name: np.asarray(col) for name, col in zip(RERUN_COLUMNS, columns, strict=True)}
    arrays["spin_thrusters_on"] = arrays["spin_thrusters_on"].astype(bool)
    return RerunTrack(**arrays, filled=np.asarray(cycles.filled))
