"""What a run produced, as flat row values: outcomes from truth, and the ground replay's results.

This is the one module that reads simulate and replay results (``SimulationResult`` truth and
onboard tables; ``ReplayResult.anomalies``, ``.reconstruction`` and ``.recording.report``): when
their shapes change, only this adapter changes. Truth comes from the plant's state, never from
the recording.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ..ground.events import KINDS, SEVERITIES


@dataclass(frozen=True)
class OutcomeConfig:
    """How a run is judged from its truth.

    settled_rate_rad_s: the transverse rate under which the nutation counts as removed (the
    issue's 2 mrad/s, the final deadband). end_window_s: the end of the run averaged for the
    final transverse rate and nutation (several nutation periods at 60 rpm, s).
    """

    settled_rate_rad_s: float = 2e-3
    end_window_s: float = 10.0


TRUTH_COLUMNS = {
    "stable": "boolean",
    "final_spin_error_rpm": "float64",
    "settle_time_s": "float64",
    "peak_nutation_deg": "float64",
    "final_nutation_deg": "float64",
    "final_transverse_rate_mrad_s": "float64",
    "axial_on_s": "float64",
    "spin_on_s": "float64",
}
"""Truth outcome columns and their dtypes (NaN / NA in a failed run)."""

_ESTIMATES = (("spin_rpm", "spin_rpm"), ("nutation_deg", "nutation_deg"),
              ("omega_x", "omega_x"), ("omega_y", "omega_y"))

GROUND_COLUMNS: dict[str, str] = {
    "frames_kept": "Int64", "records_lost": "Int64", "samples_missing": "Int64",
    **{f"anomalies_{s}": "Int64" for s in SEVERITIES},
    **{f"anomaly_{k}": "Int64" for k in KINDS},
    "best_final_spin_rpm": "float64", "best_max_nutation_deg": "float64",
    **{f"err_{name}_rms": "float64" for name, _ in _ESTIMATES},
    **{f"nerr_{name}_rms": "float64" for name, _ in _ESTIMATES},
    **{f"nerr_{name}_mean": "float64" for name, _ in _ESTIMATES},
    "nerr_power_rms": "float64", "nerr_power_mean": "float64", "power_windows": "Int64",
}
"""Ground result columns (replay against truth) and their dtypes; NA without a replay."""


def truth_outcome(sim: Any, config: OutcomeConfig = OutcomeConfig()) -> dict[str, Any]:
    """Outcome columns from a ``SimulationResult``: truth table (t s, omega_* rad/s,
    nutation_deg, spin_rpm) and the onboard commands actually executed by the plant.

    stable: the transverse rate at the end is no larger than at the start, or is settled.
    final_spin_error_rpm: final true spin minus the target (the final spin rate when the
    spin-down is enabled, else the initial spin). settle_time_s: when the transverse rate last
    rose above the settled level (0 if never above, NaN if still above at the end).
    """
    truth, onboard, sc = sim.truth, sim.onboard, sim.scenario
    t = truth["t"].to_numpy()
    wt = np.hypot(truth["omega_x"].to_numpy(), truth["omega_y"].to_numpy())
    end = t >= t[-1] - config.end_window_s
    final_wt = float(np.sqrt(np.mean(wt[end] ** 2)))
    above = np.flatnonzero(wt >= config.settled_rate_rad_s)
    if above.size == 0:
        settle = 0.0
    elif above[-1] == len(t) - 1:
        settle = math.nan
    else:
        settle = float(t[above[-1] + 1])
    spin_down = sc.section("controller")["spin_down"] and sc.section("actuators")[
        "thrusters_enabled"]
    target = sc.section("controller")["final_spin_rpm"] if spin_down else sc.section(
        "initial")["spin_rpm"]
    cycle_s = sc.section("controller")["cycle_ms"] / 1000.0
    return {
        "stable": bool(final_wt <= max(wt[0], config.settled_rate_rad_s)),
        "final_spin_error_rpm": float(truth["spin_rpm"].iloc[-1] - target),
        "settle_time_s": settle,
        "peak_nutation_deg": float(truth["nutation_deg"].max()),
        "final_nutation_deg": float(truth["nutation_deg"].to_numpy()[end].mean()),
        "final_transverse_rate_mrad_s": final_wt * 1000.0,
        "axial_on_s": float(onboard["axial_on_ms"].sum() / 1000.0),
        "spin_on_s": float(onboard["spin_thrusters_on"].astype(float).sum() * cycle_s),
    }


def _decode_and_anomaly_counts(result: Any) -> dict[str, Any]:
    """The decode totals and the anomaly counts (by severity, by kind) of one replay."""
    report = result.recording.report
    row: dict[str, Any] = {
        "frames_kept": report.frames_kept,
        "records_lost": report.records_lost,
        "samples_missing": report.samples_missing,
    }
    row.update({f"anomalies_{s}": sum(a.severity == s for a in result.anomalies)
                for s in SEVERITIES})
    row.update({f"anomaly_{k}": sum(a.kind == k for a in result.anomalies) for k in KINDS})
    return row


def ground_outcome(result: Any, truth: pd.DataFrame) -> dict[str, Any]:
    """Ground columns from a ``ReplayResult`` measured against the run's truth table.

    err_*_rms: RMS of best estimate minus truth over the pass (rpm, deg, rad/s); nerr_*_rms and
    nerr_*_mean: RMS and mean of that error divided by the estimate's one-sigma (about 1 and 0
    when the sigmas are honest); the same for the dissipated power of each dissipation window
    (nerr_power_*, against the truth at the window's middle; NaN without windows).
    """
    rec = result.reconstruction
    row = _decode_and_anomaly_counts(result)
    t = np.asarray(rec["t"], dtype=float)
    row["best_final_spin_rpm"] = float(np.asarray(rec["best_spin_rpm"])[-1])
    row["best_max_nutation_deg"] = float(np.nanmax(np.asarray(rec["best_nutation_deg"])))
    for name, truth_col in _ESTIMATES:
        true = np.interp(t, truth["t"].to_numpy(), truth[truth_col].to_numpy())
        err = np.asarray(rec[f"best_{name}"], dtype=float) - true
        sigma = np.asarray(rec[f"sigma_{name}"], dtype=float)
        ok = np.isfinite(err)
        row[f"err_{name}_rms"] = float(np.sqrt(np.mean(err[ok] ** 2))) if ok.any() else math.nan
        ok &= np.isfinite(sigma) & (sigma > 0.0)
        z = err[ok] / sigma[ok]
        row[f"nerr_{name}_rms"] = float(np.sqrt(np.mean(z * z))) if ok.any() else math.nan
        row[f"nerr_{name}_mean"] = float(np.mean(z)) if ok.any() else math.nan
    row.update(power_outcome(result, truth))
    return row


def power_outcome(result: Any, truth: pd.DataFrame) -> dict[str, Any]:
    """Normalized errors of the dissipated power per dissipation window, against the truth
    (W) at the window's middle: nerr_power_rms, nerr_power_mean and power_windows."""
    win = result.view.analysis.dissipation
    mid = 0.5 * (np.asarray(win.t_start) + np.asarray(win.t_end))
    true = np.interp(mid, truth["t"].to_numpy(), truth["dissipation_w"].to_numpy())
    z = (np.asarray(win.power_w) - true) / np.asarray(win.sigma_w)
    z = z[np.isfinite(z)]
    return {"nerr_power_rms": float(np.sqrt(np.mean(z * z))) if len(z) else math.nan,
            "nerr_power_mean": float(np.mean(z)) if len(z) else math.nan,
            "power_windows": len(z)}


def batch_outcome(result: Any) -> dict[str, Any]:
    """replay-batch columns of one recording: decode totals, anomalies, key estimates."""
    rec = result.reconstruction
    row = {"format": result.recording.format,
           "pass_length_s": float(np.asarray(rec["t"])[-1]),
           **_decode_and_anomaly_counts(result)}
    row["best_first_spin_rpm"] = float(np.asarray(rec["best_spin_rpm"])[0])
    row["best_final_spin_rpm"] = float(np.asarray(rec["best_spin_rpm"])[-1])
    row["best_max_nutation_deg"] = float(np.nanmax(np.asarray(rec["best_nutation_deg"])))
    row["report"] = str(result.report_path)
    return row


BATCH_COLUMNS: dict[str, str] = {
    "format": "string", "pass_length_s": "float64",
    "frames_kept": "Int64", "records_lost": "Int64", "samples_missing": "Int64",
    **{f"anomalies_{s}": "Int64" for s in SEVERITIES},
    **{f"anomaly_{k}": "Int64" for k in KINDS},
    "best_first_spin_rpm": "float64", "best_final_spin_rpm": "float64",
    "best_max_nutation_deg": "float64", "report": "string",
}
"""replay-batch result columns and their dtypes (NA for a recording that failed)."""


CALIBRATED = {"spin_rpm": "spin rate", "nutation_deg": "nutation angle",
              "omega_x": "omega_x", "omega_y": "omega_y", "power": "dissipated power"}
"""Column stem -> quantity whose sigma is calibrated (nerr_<stem>_rms and _mean per run)."""

CALIBRATION_RMS = (0.7, 1.4)
"""Honest sigmas: the pooled RMS of the normalized errors lies within these (issue 13)."""
CALIBRATION_MEAN = 0.5
"""and their mean within +- this."""


def calibration_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per calibrated quantity over the ok runs: the pooled RMS and the mean of the normalized
    error (each run weighs alike), the runs used, and whether both are within the bounds."""
    ok = runs[runs["status"] == "ok"]
    rows = []
    for stem, what in CALIBRATED.items():
        rms = ok[f"nerr_{stem}_rms"].astype(float).to_numpy()
        mean = ok[f"nerr_{stem}_mean"].astype(float).to_numpy()
        keep = np.isfinite(rms) & np.isfinite(mean)
        r = float(np.sqrt(np.mean(rms[keep] ** 2))) if keep.any() else math.nan
        m = float(np.mean(mean[keep])) if keep.any() else math.nan
        rows.append({"quantity": what, "runs": int(keep.sum()), "rms": r, "mean": m,
                     "within": bool(CALIBRATION_RMS[0] <= r <= CALIBRATION_RMS[1]
                                    and abs(m) <= CALIBRATION_MEAN)})
    return pd.DataFrame(rows)
