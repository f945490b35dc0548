"""Rerun the onboard SDANC on the decoded cycles (DESIGN.md principle 1).

The same ``Sdanc`` class that flew in the simulator steps through the recorded cycles, so on a
full-rate recording it reproduces the onboard commands and estimates exactly; any difference is
an ``onboard_ground_mismatch``. With other ``ControllerParams`` (``--params`` / ``--set``) the
rerun answers what-if questions.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..params import ControllerParams
from ..sdanc.controller import Sdanc
from .cycles import PassCycles

RERUN_COLUMNS = (
    "omega_x", "omega_y", "spin_rate", "alpha_z", "misalignment", "deadband_rad", "mode",
    "axial_thruster", "axial_on_ms", "spin_thrusters_on", "zcd_count", "sun_count", "innovation",
    "acc_source",
)


def rerun(cycles: PassCycles, params: ControllerParams) -> pd.DataFrame:
    """Step the SDANC through every cycle; one row per cycle, SI (columns RERUN_COLUMNS).

    ``innovation`` is the TRE measurement residual y - (x1 + x3) of each cycle, rad/s.
    """
    controller = Sdanc(params)
    rows = []
    append = rows.append
    for inp in cycles.inputs():
        out, debug = controller.step(inp)
        append((
            out.omega_x_hat, out.omega_y_hat, out.spin_rate_hat, out.alpha_z_hat,
            out.misalignment_hat, out.deadband_rad, out.mode, out.axial_thruster,
            out.axial_on_ms, out.spin_thrusters_on, out.zcd_count, out.sun_count,
            debug.residual, debug.acc_source,
        ))
    frame = pd.DataFrame(rows, columns=list(RERUN_COLUMNS))
    frame["spin_thrusters_on"] = frame["spin_thrusters_on"].astype(bool)
    frame["filled"] = np.asarray(cycles.filled)
    return frame
