"""The ``write`` stage of the replay: every post-pass product into the output directory.

* ``reconstruction.csv`` and ``reconstruction.parquet`` (``tables``): one row per control cycle,
  started ahead (``start_tables``) so that they are written while the detectors run;
* ``anomalies.json`` (``anomalies_json``): the anomalies and the DecodeReport;
* ``report.html`` with its PNG figures (``report``, ``figures``), started ahead too
  (``start_report``): the reconstruction's figures are drawn while the detectors run;
* ``reconstruction.mcap`` (``reconstruction_mcap``): the telemetry plus the ground channels, for
  Foxglove (layout: ``docs/foxglove-layout.json``); an input that is not copied as it is (a CAN
  log) is re-encoded in a worker once the pass is assembled (``start_telemetry``).
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ...parallel import Beside, Here, ahead, beside, beside_fed
from ...telemetry.recording import Recording
from ...telemetry.report import DecodeReport
from ..estimator_settings import WorkerSettings
from ..events import Anomaly
from .anomalies_json import write_anomalies_json
from .reconstruction_mcap import write_reconstruction_mcap, write_telemetry
from .report import ReportInputs, draw_report, load_drawing_stack
from .tables import write_tables


@dataclass(frozen=True)
class Products:
    """The paths of the files ``write`` produced, and the seconds each writer took (keys
    ``tables``, ``anomalies_json``, ``report``, ``reconstruction_mcap``)."""

    csv: Path
    parquet: Path
    anomalies_json: Path
    report: Path
    reconstruction_mcap: Path
    seconds: Mapping[str, float] = field(default_factory=dict)


def start_tables(reconstruction: pd.DataFrame, out_dir: Path,
                 timeout_s: float = WorkerSettings().report_s) -> Beside | Here:
    """Start writing the CSV and Parquet tables in a forked worker (the table is all they need,
    so they are written while the detectors run); its ``result()``: ((csv path, parquet path),
    wall seconds), written here where no worker could be forked or it stalled past
    ``timeout_s``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return ahead(_timed_tables, reconstruction, out_dir, timeout_s=timeout_s)


def _timed_tables(reconstruction: pd.DataFrame, out_dir: Path) -> tuple[tuple[Path, Path], float]:
    t0 = time.perf_counter()
    return write_tables(reconstruction, out_dir), time.perf_counter() - t0


class TelemetryCopy:
    """The input's frames re-encoded as an MCAP for ``reconstruction.mcap`` (a CAN log, or a
    damaged MCAP: ``start_telemetry``), into a hidden file of the output directory."""

    def __init__(self, out_dir: Path, recording: Recording, reread: Callable[[], Recording],
                 timeout_s: float) -> None:
        fd, name = tempfile.mkstemp(dir=out_dir, prefix=".telemetry-", suffix=".mcap")
        os.close(fd)
        self.path = Path(name)
        self._recording = recording
        self._job = beside(_write_telemetry, self.path, recording, reread, timeout_s=timeout_s)

    @property
    def ahead(self) -> bool:
        """Being written by a worker (which holds its own copy of the frames): the caller may
        release them."""
        return self._job is not None

    def wait(self) -> Path:
        """The file, once written (written here where no worker could be forked)."""
        if self._job is None:
            _write_telemetry(self.path, self._recording, None)
        else:
            self._job.result()
        self._job = None
        return self.path

    def discard(self) -> None:
        """Stop writing it (if it still is) and delete it."""
        if self._job is not None:
            self._job.cancel()
            self._job = None
        self.path.unlink(missing_ok=True)


def start_telemetry(out_dir: Path, recording: Recording, reread: Callable[[], Recording],
                    timeout_s: float = WorkerSettings().report_s) -> TelemetryCopy:
    """Start re-encoding ``recording``'s frames as an MCAP in a forked worker (once the pass is
    assembled: the frames are not needed here after that). ``reread``: decodes the input again,
    for a worker that failed after the caller released its frames."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return TelemetryCopy(out_dir, recording, reread, timeout_s)


def _write_telemetry(path: Path, recording: Recording,
                     reread: Callable[[], Recording] | None) -> None:
    """``write_telemetry``, from the input decoded again where the frames were released (the
    worker's job rerun here)."""
    if not len(recording) and reread is not None:
        recording = reread()
    write_telemetry(path, recording)


class ReportJob:
    """The report being drawn (``start_report``): a worker started before the reconstruction
    exists loads the drawing stack meanwhile; the reconstruction's figures start once ``draw``
    gives it the table, the anomaly timeline and the page wait for ``send``."""

    def __init__(self, out_dir: Path, title: str, timeout_s: float) -> None:
        self._args = (out_dir, title)
        self._values: list[Any] = []  # what ``_timed_draw`` receives where no worker runs it
        self._job = beside_fed(_timed_draw, *self._args, timeout_s=timeout_s)

    def draw(self, rec: pd.DataFrame) -> None:
        """Give the report the reconstruction table: its figures are drawn from now on."""
        self._give(rec)

    def send(self, inputs: ReportInputs) -> None:
        """Give the report what the later stages found."""
        self._give(inputs)

    def _give(self, value: Any) -> None:
        if self._job is not None:
            self._job.send(value)  # which keeps it, for a rerun here
        else:
            self._values.append(value)

    def result(self) -> tuple[Path, float]:
        """Wait for the report (after ``draw`` and ``send``): (HTML path, seconds the drawing
        took where it ran). Drawn here where no worker could be forked, or if it stalled."""
        if self._job is None:
            values = iter(self._values)
            return _timed_draw(*self._args, lambda: next(values))
        return self._job.result()

    def cancel(self) -> None:
        """Stop drawing (a later stage failed)."""
        if self._job is not None:
            self._job.cancel()


def start_report(out_dir: Path, title: str,
                 timeout_s: float = WorkerSettings().report_s) -> ReportJob:
    """Start the report of a replay into ``out_dir`` in a forked worker, before its
    reconstruction exists (the worker imports matplotlib while the estimate runs; ``draw`` gives
    it the table, ``send`` the anomalies); ``timeout_s``: the longest the worker may stay silent
    after it was given work before it is killed and the report drawn here, s."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return ReportJob(out_dir, title, timeout_s)


def _timed_draw(out_dir: Path, title: str, receive: Callable[[], Any]) -> tuple[Path, float]:
    """``draw_report`` of the table ``receive()`` gives first, on the inputs it gives next, and
    its wall seconds (measured where it runs, the waits for the two excluded)."""
    waited = 0.0

    def timed(get: Callable[[], Any]) -> Any:
        nonlocal waited
        w0 = time.perf_counter()
        value = get()
        waited += time.perf_counter() - w0
        return value

    t0 = time.perf_counter()
    load_drawing_stack()
    rec = timed(receive)
    path = draw_report(out_dir, title, rec, lambda: timed(receive))
    return path, time.perf_counter() - t0 - waited


def write(
    out_dir: Path,
    *,
    tables: Beside | Here,
    report: ReportJob,
    telemetry: TelemetryCopy | None,
    reconstruction: pd.DataFrame,
    anomalies: Sequence[Anomaly],
    decode: DecodeReport,
    recording: Recording,
    metadata: Mapping[str, str],
    input_path: Path,
    summary: Sequence[tuple[str, str]],
    worker: WorkerSettings = WorkerSettings(),
) -> Products:
    """Write every product of one replay into ``out_dir`` (created if missing).

    tables: the CSV and Parquet tables being written (``start_tables``) and report: the report
    being drawn (``start_report``), both of the same reconstruction; telemetry: the input's
    frames re-encoded (``start_telemetry``; None where the input MCAP is copied as it is; the
    file is deleted once used); reconstruction: the
    per-cycle table (``replay.reconstruction_table``); anomalies: the detectors' events; decode:
    the recording's DecodeReport; recording: the decoded input (its format and frames);
    metadata: the recording's metadata fit to show (the configure stage's: a v1 recording's
    scenario cut to its onboard part); input_path: the file replayed; summary: (label, text)
    rows shown at the top of the report; worker: when the MCAP is written in two halves
    (``reconstruction_mcap``) and how long its worker may stay silent.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    seconds: dict[str, float] = {}
    doc = _timed(seconds, "anomalies_json", write_anomalies_json, out_dir, input_path, decode,
                 anomalies)
    # the report's worker takes the anomalies and finishes the page while the MCAP is written
    # here (on one core, or if the worker stalls, the report is drawn here after)
    report.send(ReportInputs(anomalies, decode.to_dict(), dict(metadata), summary))
    try:
        mcap = _timed(seconds, "reconstruction_mcap", write_reconstruction_mcap, out_dir,
                      rec=reconstruction, anomalies=anomalies, recording=recording,
                      metadata=metadata, input_path=input_path,
                      telemetry=None if telemetry is None else telemetry.wait(),
                      split_min_chunks=worker.mcap_split_min_chunks, timeout_s=worker.report_s)
    finally:
        if telemetry is not None:
            telemetry.discard()
    (csv, parquet), seconds["tables"] = tables.result()
    page, seconds["report"] = report.result()
    return Products(csv, parquet, doc, page, mcap, seconds)


def _timed(seconds: dict[str, float], name: str, fn: Callable[..., Any], *args: Any,
           **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)``, its wall seconds recorded under ``name``."""
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    seconds[name] = time.perf_counter() - t0
    return out


__all__ = ["Products", "ReportJob", "TelemetryCopy", "start_report", "start_tables",
           "start_telemetry", "write"]
