"""The closed loop: plant, sensors and the onboard SDANC at the fixed control cycle.

Each cycle the plant is sampled at the cycle boundary (truth, accelerometer counts, completed sun
pulses), the SDANC sees only the sensor outputs, and its commands drive the plant over the next
cycle. The telemetry frames the spacecraft would send are collected on the way; truth is kept
beside them for tests and validation only (DESIGN.md principle 3), and the recording carries only
``recording_metadata``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from datetime import datetime
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from . import __version__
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
    SpinThrusterState,
    SunPulse,
)
from .telemetry.stream import write_stream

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


def simulate(
    scenario: Scenario, progress: Callable[[float], None] | None = None
) -> SimulationResult:
    """Run ``scenario`` in closed loop. ``progress`` (if given) is called with the fraction done."""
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
    progress_every = max(1, n_cycles // 100)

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
        due = tuple(p for p in pending if pulse_due(p, sclk))
        pending = [p for p in pending if not pulse_due(p, sclk)]
        raw, healthy = plant.accelerometer_counts()
        out, _ = controller.step(CycleInput(sclk, raw, healthy, due))

        frames.append(AccSample(k % 256, sclk, raw[0], raw[1], healthy[0], healthy[1]))
        frames.extend(SunPulse(p.edge_us, p.width_us) for p in due)
        if out.axial_on_ms > 0:
            frames.append(AxialCommand(sclk, out.axial_thruster, out.axial_on_ms))
        if out.spin_thrusters_on != spin_state:
            spin_state = out.spin_thrusters_on
            frames.append(SpinThrusterState(sclk, spin_state))
        housekeeping_at.append(len(frames))
        frames.append(None)  # the cycle's housekeeping, put on the wire grid after the loop
        housekeeping.append((
            sclk, out.spin_rate_hat, out.alpha_z_hat, out.omega_x_hat, out.omega_y_hat,
            out.misalignment_hat, out.deadband_rad * 1000.0, out.mode, out.zcd_count,
            out.sun_count,
        ))

        truth = plant.truth()
        wx, wy, wz = truth.omega
        truth_rows.append((
            t, wx, wy, wz, *truth.q, math.degrees(truth.nutation_rad), wz / RPM,
            truth.energy_j, truth.momentum_nms, truth.dissipation_w,
        ))
        onboard_rows.append((
            t, out.omega_x_hat, out.omega_y_hat, out.spin_rate_hat / RPM, out.alpha_z_hat,
            out.misalignment_hat, out.deadband_rad * 1000.0, out.mode, out.axial_on_ms,
            out.spin_thrusters_on,
        ))
        if progress is not None and k % progress_every == 0:
            progress(k / n_cycles if n_cycles else 1.0)
        if k == n_cycles:
            break
        plant.advance(
            cycle_s,
            axial_thruster=out.axial_thruster,
            axial_on_s=out.axial_on_ms / 1000.0,
            spin_on=out.spin_thrusters_on,
        )
    for at, frame in zip(housekeeping_at, housekeeping_frames(housekeeping), strict=True):
        frames[at] = frame
    return SimulationResult(scenario, truth_rows, onboard_rows, frames)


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
        "software_version": __version__,
    }


def write_csv(columns: tuple[str, ...], rows: list[tuple], path: Path) -> None:
    """``rows`` (floats, ints, bools) as CSV under the header ``columns``: byte for byte what
    ``pandas.DataFrame(rows).to_csv(path, index=False)`` writes (shortest round-trip floats,
    NaN as an empty cell), several times faster than pandas' cell-by-cell float formatting."""
    with open(path, "w", encoding="utf-8", newline="") as f:
        f.write(",".join(columns) + "\n")
        for row in rows:
            line = ",".join(map(repr, row))
            if "nan" in line:
                line = ",".join("" if v != v else repr(v) for v in row)
            f.write(line + "\n")


def save_run(
    result: SimulationResult, out_dir: Path, formats: tuple[str, ...] = ("mcap",)
) -> list[Path]:
    """Write truth.csv, onboard.csv, scenario.toml and the telemetry files; returns their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "truth.csv", out_dir / "onboard.csv", out_dir / "scenario.toml"]
    write_csv(TRUTH_COLUMNS, result.truth_rows, paths[0])
    write_csv(ONBOARD_COLUMNS, result.onboard_rows, paths[1])
    paths[2].write_text(result.scenario.to_toml(), encoding="utf-8")
    metadata = recording_metadata(result.scenario)
    for fmt in dict.fromkeys(("mcap", *formats)):
        path = out_dir / f"telemetry.{fmt}"
        write_stream(result.frames, path, fmt, metadata)
        paths.append(path)
    return paths
