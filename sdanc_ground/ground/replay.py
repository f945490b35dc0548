"""``replay``: decode a pass, rerun the SDANC, smooth, detect, and write the post-pass products.

Writes into the output directory: ``reconstruction.csv`` and ``.parquet`` (one row per control
cycle: the rerun, the ground best estimate ``best_*`` with one-sigma ``sigma_*``, and the
telemetered onboard housekeeping ``onboard_*``), ``anomalies.json``, ``report.html`` with the
figures as PNG, and ``reconstruction.mcap`` (telemetry plus ground channels, for Foxglove); the
``write`` stage is ``ground.products``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd

from ..memory import give_back
from ..params import RPM, ControllerParams
from ..telemetry import contract
from ..telemetry.recording import Recording
from ..telemetry.stream import open_stream
from .best_estimate import BestEstimate
from .configure import configure
from .cycles import PassCycles, assemble
from .detectors import (
    DetectionView,
    DetectorConfigs,
    detection_view,
    detector_configs,
    run_detectors,
)
from .estimate import estimate
from .estimator_settings import EstimatorSettings, SpinFitSettings, estimator_settings
from .events import Anomaly, severity_rank
from .loss import loss_by_kind
from .products import start_report, start_tables, start_telemetry, write
from .products.reconstruction_mcap import copies_input
from .rerun import RerunTrack


@dataclass
class ReplayResult:
    """What a replay produced, and how long each stage took (s)."""

    reconstruction: pd.DataFrame
    anomalies: list[Anomaly]
    recording: Recording
    """The decoded input: report, metadata, format; its frames are released after assembly
    when the products copy the input file (an intact MCAP)."""
    out_dir: Path
    report_path: Path
    summary: list[tuple[str, str]]
    view: DetectionView
    timings: dict[str, float] = field(default_factory=dict)
    write_seconds: dict[str, float] = field(default_factory=dict)
    """The ``report`` (write) stage split by product (``products.Products.seconds``)."""

    def worst_severity(self) -> str | None:
        if not self.anomalies:
            return None
        return max((a.severity for a in self.anomalies), key=severity_rank)


def replay_parameters(recording: Recording, params_file: Path | None,
                      overrides: Sequence[str]
                      ) -> tuple[ControllerParams, DetectorConfigs, EstimatorSettings, dict]:
    """The configure stage: the rerun's parameter load, the detector configuration, the
    estimate stage's settings and the recording's metadata fit to show (``configure``)."""
    config = configure(recording, params_file, overrides)
    estimators = estimator_settings({**config.estimators, "sdanc": config.sdanc})
    return config.controller, detector_configs(config.detectors), estimators, config.metadata


def housekeeping_grid() -> Callable[[str, np.ndarray], np.ndarray]:
    """The wire grid of housekeeping fields, vectorised (``telemetry.contract.grid``)."""
    return partial(contract.grid, "housekeeping")


def reconstruction_table(cycles: PassCycles, rr: RerunTrack, best: BestEstimate,
                         params: ControllerParams,
                         knot_spacing_s: float = SpinFitSettings().knot_spacing_s
                         ) -> pd.DataFrame:
    """The per-cycle table of reconstruction.csv: rerun, best_*, sigma_*, onboard_* columns.

    knot_spacing_s: the spin fit's knot spacing (s), which sets the sigma of alpha_z."""
    inertia = params.inertia
    spin = rr.spin_rate
    ht = np.hypot(inertia.ix * rr.omega_x, inertia.iy * rr.omega_y)
    ob = cycles.onboard
    table = {
        "t": cycles.t,
        "sclk_ms": cycles.sclk_ms,
        "spin_rpm": spin / RPM,
        "omega_x": rr.omega_x,
        "omega_y": rr.omega_y,
        "nutation_deg": np.degrees(np.arctan2(ht, inertia.iz * np.abs(spin))),
        "alpha_z": rr.alpha_z,
        "misalignment": rr.misalignment,
        "deadband_mrad": rr.deadband_rad * 1000.0,
        "axial_thruster": rr.axial_thruster,
        "axial_on_ms": rr.axial_on_ms,
        "spin_thrusters_on": rr.spin_thrusters_on,
        "mode": rr.mode,
        "best_spin_rpm": best.spin_rate / RPM,
        "best_omega_x": best.omega_x,
        "best_omega_y": best.omega_y,
        "best_nutation_deg": np.degrees(best.nutation_rad),
        "best_alpha_z": best.alpha_z,
        "best_misalignment": best.misalignment,
        "sigma_spin_rpm": best.sigma_spin_rate / RPM,
        "sigma_omega_x": best.sigma_omega_x,
        "sigma_omega_y": best.sigma_omega_y,
        "sigma_nutation_deg": np.degrees(best.sigma_nutation_rad),
        # a slope between two knots of independent error
        "sigma_alpha_z": best.sigma_spin_rate * math.sqrt(2.0) / knot_spacing_s,
        "sigma_misalignment": best.sigma_misalignment,
        "onboard_spin_rpm": ob.spin_rate_hat / RPM,
        "onboard_omega_x": ob.omega_x_hat,
        "onboard_omega_y": ob.omega_y_hat,
        "onboard_alpha_z": ob.alpha_z_hat,
        "onboard_misalignment": ob.misalignment_hat,
        "onboard_deadband_mrad": ob.deadband_mrad,
        "onboard_mode": ob.mode,
        "onboard_zcd_count": ob.zcd_count,
        "onboard_sun_count": ob.sun_count,
        "onboard_axial_thruster": cycles.axial_thruster,
        "onboard_axial_on_ms": cycles.axial_on_ms,
        "onboard_spin_thrusters_on": cycles.spin_on,
        "filled": cycles.filled,
    }
    # the columns are the stages' own arrays, not copies (pandas copies on write: the table
    # never changes them)
    return pd.DataFrame(table, copy=False)


def replay(
    input_path: Path,
    out_dir: Path,
    *,
    params_file: Path | None = None,
    overrides: Sequence[str] = (),
    progress: Callable[[str, float], None] | None = None,
    max_chunk_mb: float | None = None,
    decoded: Callable[[], Recording] | None = None,
) -> ReplayResult:
    """Replay ``input_path`` into ``out_dir``: decode -> configure -> assemble -> estimate ->
    detect -> write. ``progress(stage, fraction)`` is told as each stage starts;
    ``max_chunk_mb`` caps one decompressed chunk or container (MiB; None: the reader's default);
    ``decoded``: the wait for a decode of ``input_path`` started ahead (``decode_ahead``), with
    that cap, used instead of decoding here."""
    timings: dict[str, float] = {}

    def tell(name: str, fraction: float) -> float:
        if progress is not None:
            progress(name, fraction)
        return time.perf_counter()

    t0 = tell("decoding", 0.0)
    recording = decoded() if decoded is not None \
        else open_stream(input_path, max_chunk_mb=max_chunk_mb)
    params, config, estimators, metadata = replay_parameters(recording, params_file,
                                                               overrides)
    cycles = assemble(recording.columns, params.acc_counter_bits, str(input_path),
                      placement=recording.placement)
    telemetry, report, tables = None, None, None
    if not (copies_input(recording) and input_path.is_file()):
        # reconstruction.mcap re-encodes the frames: a worker does it now, from its own copy
        telemetry = start_telemetry(out_dir, recording,
                                    partial(open_stream, input_path, max_chunk_mb=max_chunk_mb),
                                    estimators.worker.report_s)
    if telemetry is None or (telemetry.ahead and input_path.is_file()):
        recording.release_frames()  # the frames are done here (the file can be read again)
        give_back()  # and their memory goes back to the system before more workers fork
    try:
        recording.report.loss_by_kind = {
            k.kind: k.to_dict() for k in loss_by_kind(cycles, recording.report.frames_by_kind)}
        timings["decoding"] = time.perf_counter() - t0

        tell("rerunning the SDANC and smoothing", 0.1)
        # the report's worker loads matplotlib while the estimate's workers run
        report = start_report(out_dir, input_path.name, estimators.worker.report_s)
        est = estimate(cycles, params, estimators)
        timings["estimation"], timings["smoothing"] = est.rerun_s, est.smoothing_s

        t0 = tell("detecting anomalies", 0.75)
        rec = reconstruction_table(cycles, est.rerun, est.best, params)
        # the products of the reconstruction alone start now, in workers beside the detectors
        tables = start_tables(rec, out_dir, estimators.worker.report_s)
        report.draw(rec)
        view = detection_view(cycles, est.rerun, est.best, params, recording.report, est.y,
                              est.common_mode, housekeeping_grid(), config, est.resettling,
                              est.resyncs)
        anomalies = run_detectors(view)
        timings["detection"] = time.perf_counter() - t0

        t0 = tell("writing the report", 0.85)
        summary = summary_rows(input_path, recording, rec, anomalies, est.best)
        products = write(out_dir, tables=tables, report=report, telemetry=telemetry,
                         reconstruction=rec,
                         anomalies=anomalies, decode=recording.report, recording=recording,
                         metadata=metadata, input_path=input_path, summary=summary,
                         worker=estimators.worker)
    except BaseException:
        if tables is not None:
            tables.cancel()
        if report is not None:
            report.cancel()  # a worker still waiting for the anomalies would wait forever
        if telemetry is not None:
            telemetry.discard()
        raise
    report_path = products.report
    timings["report"] = time.perf_counter() - t0
    write_seconds = products.seconds
    tell("done", 1.0)
    return ReplayResult(rec, anomalies, recording, out_dir, report_path, summary, view, timings,
                        dict(write_seconds))




def summary_rows(input_path: Path, recording: Recording, rec: pd.DataFrame,
                 anomalies: Sequence[Anomaly], best: BestEstimate) -> list[tuple[str, str]]:
    """The short summary shown on stdout and at the top of the report."""
    counts = {s: sum(a.severity == s for a in anomalies) for s in ("critical", "warning", "info")}
    last = rec.iloc[-1]
    first = rec.iloc[0]
    return [
        ("input", f"{input_path} ({recording.format}, schema {recording.report.schema_version})"),
        ("pass length", f"{last.t:.1f} s, {len(rec)} control cycles"),
        ("frames", f"{recording.report.frames_kept} kept; {recording.report.records_lost} records "
                   f"unreadable, {recording.report.samples_missing} accelerometer samples missing"),
        ("spin rate (best)", f"{first.best_spin_rpm:.3f} -> {last.best_spin_rpm:.3f} rpm "
                             f"(+- {last.sigma_spin_rpm:.4f} rpm at the end)"),
        ("nutation (best)", f"{first.best_nutation_deg:.3f} -> {last.best_nutation_deg:.3f} deg "
                            f"(max {rec.best_nutation_deg.max():.3f} deg)"),
        ("axial firings", f"{int((rec.onboard_axial_on_ms > 0).sum())} onboard, "
                          f"{int((rec.axial_on_ms > 0).sum())} rerun"),
        ("anomalies", f"{counts['critical']} critical, {counts['warning']} warning, "
                      f"{counts['info']} info"),
        ("events used by the spin fit", f"{best.sun_intervals} sun intervals, "
                                        f"{best.crossing_intervals} crossing intervals, "
                                        f"{best.rejected_events} rejected; {best.rounds} "
                                        "smooth/fit rounds"
                                        + ("" if best.converged else ", not converged")),
    ]
