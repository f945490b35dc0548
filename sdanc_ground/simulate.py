"""The closed loop: plant, sensors and the onboard SDANC at the fixed control cycle.

Each cycle the plant is sampled at the cycle boundary (truth, accelerometer counts, completed sun
pulses), the SDANC sees only the sensor outputs, and its commands drive the plant over the next
cycle. The telemetry frames the spacecraft would send are collected on the way; truth is kept
beside them for tests and validation only (DESIGN.md principle 3), and the recording carries only
``recording_metadata``.
"""

from __future__ import annotations

import gc
import math
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, fields
from datetime import datetime
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from . import software_version
from .params import RPM
from .plant import plant_from_scenario
from .scenario import ONBOARD_LOAD_KEY, Scenario
from .sdanc.controller import Sdanc
from .sdanc.interfaces import CycleInput, SunPulseEdge, pulse_due
from .telemetry import contract
from .telemetry.frames import (
    AccSample,
    AxialCommand,
    ClockCorrelation,
    Frame,
    Housekeeping,
    SdancState,
    SpinThrusterState,
    SunPulse,
)
from .telemetry.state_words import state_frames
from .telemetry.stream_writer import open_frame_writer

if TYPE_CHECKING:
    import pandas as pd

TRUTH_COLUMNS = (
    "t", "omega_x", "omega_y", "omega_z", "q0", "q1", "q2", "q3", "nutation_deg", "spin_rpm",
    "energy_j", "momentum_nms", "dissipation_w",
)
ONBOARD_COLUMNS = (
    "t", "omega_x_hat", "omega_y_hat", "spin_rpm_hat", "alpha_z_hat", "misalignment_hat",
    "deadband_mrad", "mode", "axial_on_ms", "spin_thrusters_on",
)
CLOCK_CORRELATION_PERIOD_S = 60.0
"""How often the spacecraft sends a clock-correlation frame, s."""
BLOCK_CYCLES = 6000
"""Control cycles per block written by ``simulate_to`` (5 min of flight at the 50 ms cycle, about
20 MB of rows and frames): memory stays flat, and the writers' per-block costs stay negligible."""


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run: truth and onboard rows (one per control cycle) and the frames.

    ``truth`` and ``onboard`` are the rows as pandas tables, built on first use (``save_run``
    writes the rows without them, so ``simulate`` never imports pandas).
    """

    scenario: Scenario
    truth_rows: list[tuple]
    onboard_rows: list[tuple]
    frames: list[Frame]

    @cached_property
    def truth(self) -> pd.DataFrame:
        """truth.csv's table: TRUTH_COLUMNS, SI units."""
        import pandas as pd

        return pd.DataFrame(self.truth_rows, columns=list(TRUTH_COLUMNS))

    @cached_property
    def onboard(self) -> pd.DataFrame:
        """onboard.csv's table: ONBOARD_COLUMNS."""
        import pandas as pd

        return pd.DataFrame(self.onboard_rows, columns=list(ONBOARD_COLUMNS))


def utc_epoch_ns(text: str) -> int:
    """ISO 8601 UTC (``1989-10-18T18:00:00Z``) to ns since the Unix epoch."""
    stamp = datetime.fromisoformat(text.replace("Z", "+00:00"))
    return int(round(stamp.timestamp())) * 1_000_000_000 + stamp.microsecond * 1000


@dataclass(frozen=True)
class RunBlock:
    """A run's rows and frames over consecutive control cycles (``simulate_to`` writes a run
    block by block; ``simulate`` joins them)."""

    truth_rows: list[tuple]
    onboard_rows: list[tuple]
    frames: list[Frame]


def simulate(
    scenario: Scenario, progress: Callable[[float], None] | None = None
) -> SimulationResult:
    """Run ``scenario`` in closed loop, in memory (for short runs: about 270 MB per hour of
    flight; ``simulate_to`` writes a run of any length in bounded memory). ``progress`` (if
    given) is called with the fraction done."""
    truth_rows: list[tuple] = []
    onboard_rows: list[tuple] = []
    frames: list[Frame] = []
    for block in run_blocks(scenario, progress):
        truth_rows += block.truth_rows
        onboard_rows += block.onboard_rows
        frames += block.frames
    return SimulationResult(scenario, truth_rows, onboard_rows, frames)


def simulate_to(
    scenario: Scenario, out_dir: Path, formats: tuple[str, ...] = ("mcap",),
    progress: Callable[[float], None] | None = None, block_cycles: int = BLOCK_CYCLES,
) -> list[Path]:
    """Run ``scenario`` in closed loop and write its files as it goes (``save_run``'s files, byte
    for byte), holding one block of ``block_cycles`` cycles at a time; returns the paths."""
    files = RunFiles(scenario, out_dir, formats)
    try:
        for block in run_blocks(scenario, progress, block_cycles):
            files.write(block)
    except BaseException:
        files.abort()
        raise
    files.close()
    return files.paths


def run_blocks(
    scenario: Scenario, progress: Callable[[float], None] | None = None,
    block_cycles: int = BLOCK_CYCLES,
) -> Iterator[RunBlock]:
    """The closed loop, one ``RunBlock`` per ``block_cycles`` control cycles (the last may be
    shorter).

    The cyclic garbage collector is paused until the generator is exhausted or closed (its
    automatic passes rescan every live object, about a tenth of a 900 s run; the loop makes
    almost no cycles) and run over the young generations once per block instead, so memory
    stays flat.
    """
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield from _blocks(scenario, progress, block_cycles)
    finally:
        if was_enabled:
            gc.enable()


def _blocks(
    scenario: Scenario, progress: Callable[[float], None] | None, block_cycles: int
) -> Iterator[RunBlock]:
    plant = plant_from_scenario(scenario)
    cp = scenario.controller_params()
    controller = Sdanc(cp)
    cycle_ms = int(round(cp.cycle_s * 1000.0))
    cycle_s = cycle_ms / 1000.0
    n_cycles = int(round(scenario.duration_s / cycle_s))
    tel = scenario.section("telemetry")
    epoch_ms = tel["sclk_epoch_ms"]
    utc0 = utc_epoch_ns(tel["utc_epoch"])
    corr_every = max(1, int(round(CLOCK_CORRELATION_PERIOD_S / cycle_s)))
    state_every = max(1, int(round(tel["state_period_s"] / cycle_s)))
    words_per_cycle = tel["state_words_per_cycle"]
    state_words: deque[SdancState] = deque()  # words of the latest snapshot not yet sent
    progress_every = max(1, n_cycles // 100)
    block_cycles = max(1, int(block_cycles))

    frames: list[Frame | None] = []
    housekeeping: list[tuple] = []
    housekeeping_at: list[int] = []
    truth_rows: list[tuple] = []
    onboard_rows: list[tuple] = []
    pending: list[SunPulseEdge] = []
    spin_state: bool | None = None
    for k in range(n_cycles + 1):
        sclk = epoch_ms + k * cycle_ms
        t = k * cycle_s
        if k % corr_every == 0:
            frames.append(ClockCorrelation(sclk, utc0 + (sclk - epoch_ms) * 1_000_000))
        for edge_s, width_s in plant.pop_sun_pulses():
            pending.append(
                SunPulseEdge(epoch_ms * 1000 + int(round(edge_s * 1e6)), int(round(width_s * 1e6)))
            )
        if pending:
            due = tuple(p for p in pending if pulse_due(p, sclk))
            if due:
                pending = [p for p in pending if not pulse_due(p, sclk)]
        else:
            due = ()
        raw, healthy = plant.accelerometer_counts()
        out, _ = controller.step(CycleInput(sclk, raw, healthy, due), debug=False)

        frames.append(AccSample(k % 256, sclk, raw[0], raw[1], healthy[0], healthy[1]))
        if due:
            frames.extend(SunPulse(p.edge_us, p.width_us) for p in due)
        if out.axial_on_ms > 0:
            frames.append(AxialCommand(sclk, out.axial_thruster, out.axial_on_ms))
        if out.spin_thrusters_on != spin_state:
            spin_state = out.spin_thrusters_on
            frames.append(SpinThrusterState(sclk, spin_state))
        housekeeping_at.append(len(frames))
        frames.append(None)  # the cycle's housekeeping, put on the wire grid once per block
        deadband_mrad = out.deadband_rad * 1000.0
        housekeeping.append((
            sclk, out.spin_rate_hat, out.alpha_z_hat, out.omega_x_hat, out.omega_y_hat,
            out.misalignment_hat, deadband_mrad, out.mode, out.zcd_count,
            out.sun_count,
        ))
        if k % state_every == 0:
            state_words.extend(state_frames(sclk, controller.snapshot()))
        for _ in range(min(words_per_cycle, len(state_words))):
            frames.append(state_words.popleft())

        truth = plant.truth()
        wx, wy, wz = truth.omega
        truth_rows.append((
            t, wx, wy, wz, *truth.q, math.degrees(truth.nutation_rad), wz / RPM,
            truth.energy_j, truth.momentum_nms, truth.dissipation_w,
        ))
        onboard_rows.append((
            t, out.omega_x_hat, out.omega_y_hat, out.spin_rate_hat / RPM, out.alpha_z_hat,
            out.misalignment_hat, deadband_mrad, out.mode, out.axial_on_ms,
            out.spin_thrusters_on,
        ))
        if progress is not None and k % progress_every == 0:
            progress(k / n_cycles if n_cycles else 1.0)
        if k == n_cycles or len(truth_rows) == block_cycles:
            for at, frame in zip(housekeeping_at, housekeeping_frames(housekeeping), strict=True):
                frames[at] = frame
            yield RunBlock(truth_rows, onboard_rows, frames)
            frames, housekeeping, housekeeping_at, truth_rows, onboard_rows = [], [], [], [], []
            gc.collect(1)
        if k == n_cycles:
            break
        plant.advance(
            cycle_s,
            axial_thruster=out.axial_thruster,
            axial_on_s=out.axial_on_ms / 1000.0,
            spin_on=out.spin_thrusters_on,
        )


def housekeeping_frames(rows: list[tuple]) -> list[Housekeeping]:
    """Housekeeping frames of ``rows`` (their fields in order) on the wire grid, in bulk:
    ``contract.grid`` per column equals ``contract.on_grid`` per frame value for value, at a
    tenth of the cost."""
    if not rows:
        return []
    names = [f.name for f in fields(Housekeeping)]
    columns = [contract.grid("housekeeping", name, np.asarray(column)).tolist()
               for name, column in zip(names, zip(*rows, strict=True), strict=True)]
    return [Housekeeping(*values) for values in zip(*columns, strict=True)]


def recording_metadata(scenario: Scenario) -> dict[str, str]:
    """What a recording carries besides telemetry, as a spacecraft's would: the onboard parameter
    load (what a rerun needs), the scenario name and the software version. Never the truth: the
    true spacecraft, initial state, dissipation, faults, dispersion draws and seed stay in
    truth.csv and scenario.toml beside the recording (DESIGN.md principle 3)."""
    return {
        "scenario_name": scenario.name,
        ONBOARD_LOAD_KEY: scenario.onboard_toml(),
        "software_version": software_version(),
    }


class CsvRows:
    """A CSV file written row block by row block: byte for byte what
    ``pandas.DataFrame(rows).to_csv(path, index=False)`` writes of all the rows (shortest
    round-trip floats, NaN as an empty cell), several times faster than pandas' cell-by-cell
    float formatting."""

    def __init__(self, path: Path, columns: tuple[str, ...]) -> None:
        self.file = open(path, "w", encoding="utf-8", newline="")  # noqa: SIM115 - close()
        self.file.write(",".join(columns) + "\n")

    def write(self, rows: list[tuple]) -> None:
        """Append ``rows`` (floats, ints, bools)."""
        lines = []
        for row in rows:
            line = ",".join(map(repr, row))
            if "nan" in line:
                line = ",".join("" if v != v else repr(v) for v in row)
            lines.append(line)
        if lines:
            self.file.write("\n".join(lines) + "\n")

    def close(self) -> None:
        self.file.close()

    abort = close


class RunFiles:
    """A run's files, written block by block: truth.csv, onboard.csv, scenario.toml and the
    telemetry files (``telemetry.mcap`` always, then each of ``formats``)."""

    def __init__(self, scenario: Scenario, out_dir: Path, formats: tuple[str, ...]) -> None:
        out_dir.mkdir(parents=True, exist_ok=True)
        self.paths = [out_dir / "truth.csv", out_dir / "onboard.csv", out_dir / "scenario.toml"]
        self.paths[2].write_text(scenario.to_toml(), encoding="utf-8")
        self.truth = CsvRows(self.paths[0], TRUTH_COLUMNS)
        self.onboard = CsvRows(self.paths[1], ONBOARD_COLUMNS)
        metadata = recording_metadata(scenario)
        self.telemetry = []
        for fmt in dict.fromkeys(("mcap", *formats)):
            path = out_dir / f"telemetry.{fmt}"
            self.telemetry.append(open_frame_writer(path, fmt, metadata))
            self.paths.append(path)

    def write(self, block: RunBlock) -> None:
        """Append one block of rows and frames to every file."""
        self.truth.write(block.truth_rows)
        self.onboard.write(block.onboard_rows)
        for writer in self.telemetry:
            writer.write(block.frames)

    def close(self) -> None:
        """Finish every file."""
        for writer in (self.truth, self.onboard, *self.telemetry):
            writer.close()

    def abort(self) -> None:
        """Close every file as it is (the run did not complete)."""
        for writer in (self.truth, self.onboard, *self.telemetry):
            writer.abort()


def save_run(
    result: SimulationResult, out_dir: Path, formats: tuple[str, ...] = ("mcap",)
) -> list[Path]:
    """Write truth.csv, onboard.csv, scenario.toml and the telemetry files; returns their paths."""
    files = RunFiles(result.scenario, out_dir, formats)
    files.write(RunBlock(result.truth_rows, result.onboard_rows, result.frames))
    files.close()
    return files.paths
