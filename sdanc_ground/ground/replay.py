"""``replay``: decode a pass, rerun the SDANC, smooth, detect, and write the post-pass products.

Writes into the output directory: ``reconstruction.csv`` and ``.parquet`` (one row per control
cycle: the rerun, the ground best estimate ``best_*`` with one-sigma ``sigma_*``, and the
telemetered onboard housekeeping ``onboard_*``), ``anomalies.json``, ``report.html`` and the
figures as PNG.
"""

from __future__ import annotations

import json
import math
import time
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from .. import __version__
from ..errors import UsageError
from ..params import RPM, ControllerParams
from ..scenario import Scenario, deep_update, parse_set
from ..telemetry.can_codec import default_codec, grid_specs
from ..telemetry.recording import Recording
from ..telemetry.stream import open_stream
from .anomalies import DetectorConfig, PassView, run_detectors
from .best_estimate import BestEstimate
from .cycles import PassCycles, assemble
from .estimate import estimate
from .estimator_settings import EstimatorSettings, SpinFitSettings, estimator_settings
from .events import Anomaly, severity_rank
from .report import write_report
from .rerun import RerunTrack


@dataclass
class ReplayResult:
    """What a replay produced, and how long each stage took (s)."""

    reconstruction: pd.DataFrame
    anomalies: list[Anomaly]
    recording: Recording
    out_dir: Path
    report_path: Path
    summary: list[tuple[str, str]]
    view: PassView
    timings: dict[str, float] = field(default_factory=dict)

    def worst_severity(self) -> str | None:
        if not self.anomalies:
            return None
        return max((a.severity for a in self.anomalies), key=severity_rank)


def replay_parameters(recording: Recording, params_file: Path | None,
                      overrides: Sequence[str]
                      ) -> tuple[ControllerParams, DetectorConfig, EstimatorSettings]:
    """Controller parameters for the rerun, the detector configuration and the estimators'.

    Start from the scenario the recording carries in its metadata (MCAP), else the reference
    configuration; then a ``--params`` TOML file (scenario format: its ``[controller]``,
    ``[sensors]`` and ``[actuators]`` matter), then ``--set`` overrides. Keys under
    ``detectors.`` set ``DetectorConfig`` fields (for example ``detectors.dissipation_limit_w``);
    keys under ``smoother.`` and ``spin_fit.`` set the ground estimators' tunables.
    """
    data: dict = {}
    text = recording.metadata.get("scenario")
    if text:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError:
            data = {}
    if params_file is not None:
        try:
            deep_update(data, tomllib.loads(params_file.read_text(encoding="utf-8")))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise UsageError(f"{params_file}: cannot read parameters: {exc}") from None
    given = parse_set(overrides)
    det = given.pop("detectors", {})
    estimators = estimator_settings({k: given.pop(k) for k in ("smoother", "spin_fit", "sdanc")
                                     if k in given})
    deep_update(data, given)
    for key in ("faults", "dispersion"):
        data.pop(key, None)  # truth-side keys: the rerun never sees them
    scenario = Scenario.from_dict(data)
    params = scenario.controller_params()
    if not text and "initial_spin_rpm" not in data.get("controller", {}):
        first = next((f for f in recording.frames if f.KIND == "housekeeping"), None)
        if first is not None:  # the onboard estimate it started from is the first telemetered
            params = replace(params, initial_spin_rpm=abs(first.spin_rate_hat) / RPM)
    known = DetectorConfig.__dataclass_fields__
    bad = [k for k in det if k not in known]
    if bad:
        raise UsageError(f"unknown detector key 'detectors.{bad[0]}'; known: {', '.join(known)}")
    config = DetectorConfig(**{k: float(v) for k, v in det.items()})
    return params, config, estimators


def housekeeping_grid() -> Callable[[str, np.ndarray], np.ndarray]:
    """Vectorised on-grid for housekeeping fields (the arithmetic of ``fast_on_grid``)."""
    specs = {g.field: g for g in grid_specs(default_codec(), "housekeeping")}

    def grid(name: str, values: np.ndarray) -> np.ndarray:
        g = specs[name]
        v = np.clip(np.asarray(values, dtype=float),
                    -np.inf if g.lo is None else g.lo, np.inf if g.hi is None else g.hi)
        return np.round((v - g.offset) / g.scale) * g.scale + g.offset

    return grid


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
    return pd.DataFrame(table)


def replay(
    input_path: Path,
    out_dir: Path,
    *,
    params_file: Path | None = None,
    overrides: Sequence[str] = (),
    progress: Callable[[str, float], None] | None = None,
) -> ReplayResult:
    """Replay ``input_path`` into ``out_dir``: decode -> configure -> assemble -> estimate ->
    detect -> write. ``progress(stage, fraction)`` is told as each stage starts."""
    timings: dict[str, float] = {}

    def tell(name: str, fraction: float) -> float:
        if progress is not None:
            progress(name, fraction)
        return time.perf_counter()

    t0 = tell("decoding", 0.0)
    recording = open_stream(input_path)
    params, config, estimators = replay_parameters(recording, params_file, overrides)
    cycles = assemble(recording.frames, params.acc_counter_bits, str(input_path))
    timings["decoding"] = time.perf_counter() - t0

    tell("rerunning the SDANC and smoothing", 0.1)
    est = estimate(cycles, params, estimators)
    timings["estimation"], timings["smoothing"] = est.rerun_s, est.smoothing_s

    t0 = tell("detecting anomalies", 0.75)
    view = PassView(cycles, est.rerun, est.best, params, recording.report, est.y,
                    est.common_mode, config, est.resettling, est.resyncs)
    anomalies = run_detectors(view, housekeeping_grid())
    timings["detection"] = time.perf_counter() - t0

    t0 = tell("writing the report", 0.85)
    out_dir.mkdir(parents=True, exist_ok=True)
    rec = reconstruction_table(cycles, est.rerun, est.best, params)
    table = pa.Table.from_pandas(rec, preserve_index=False)
    pa_csv.write_csv(table, out_dir / "reconstruction.csv")  # pandas' writer is 10x slower
    pq.write_table(table, out_dir / "reconstruction.parquet")
    decode = recording.report.to_dict()
    doc = {
        "input": str(input_path),
        "schema_version": recording.report.schema_version,
        "software_version": __version__,
        "anomalies": [a.to_dict() for a in anomalies],
        "decode": decode,
    }
    (out_dir / "anomalies.json").write_text(json.dumps(doc, indent=2, default=_json_default),
                                            encoding="utf-8")
    summary = summary_rows(input_path, recording, rec, anomalies, est.best)
    report_path = write_report(
        out_dir, title=input_path.name, rec=rec, anomalies=anomalies, decode=decode,
        metadata={k: v for k, v in recording.metadata.items()}, summary=summary,
    )
    timings["report"] = time.perf_counter() - t0
    tell("done", 1.0)
    return ReplayResult(rec, anomalies, recording, out_dir, report_path, summary, view, timings)


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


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
                                        f"{best.rejected_events} rejected"),
    ]
