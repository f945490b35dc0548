"""Simulated passes shared by the ground tests (each simulated once per test session)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest

from sdanc_ground.ground.replay import ReplayResult, replay
from sdanc_ground.scenario import load_scenario
from sdanc_ground.simulate import save_run, simulate
from sdanc_ground.telemetry.frames import Frame
from sdanc_ground.telemetry.stream import open_stream, write_stream


class Passes:
    """Simulate a scenario once, replay it (or a doctored copy), cache by name."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.sims: dict[str, Path] = {}
        self.replays: dict[str, ReplayResult] = {}

    def sim(self, name: str, scenario: str, overrides: tuple[str, ...] = ()) -> Path:
        if name not in self.sims:
            out = self.root / name
            save_run(simulate(load_scenario(scenario, overrides)), out)
            self.sims[name] = out
        return self.sims[name]

    def truth(self, name: str) -> pd.DataFrame:
        return pd.read_csv(self.sims[name] / "truth.csv")

    def replay(self, name: str, path: Path | None = None, overrides: tuple[str, ...] = (),
               key: str | None = None, params_file: Path | None = None) -> ReplayResult:
        key = key or name
        if key not in self.replays:
            src = path or self.sims[name] / "telemetry.mcap"
            self.replays[key] = replay(src, self.root / f"{key}-replay", overrides=overrides,
                                       params_file=params_file)
        return self.replays[key]

    def doctored(self, name: str, key: str, change) -> Path:
        """Write a copy of a simulated recording whose frames ``change(frames)`` returns."""
        rec = open_stream(self.sims[name] / "telemetry.mcap")
        frames: list[Frame] = change(list(rec.frames))
        path = self.root / f"{key}.mcap"
        write_stream(frames, path, "mcap", rec.metadata)
        return path


@pytest.fixture(scope="session")
def passes(tmp_path_factory) -> Passes:
    return Passes(tmp_path_factory.mktemp("passes"))


def kinds(result: ReplayResult, at_least: str = "info") -> set[str]:
    order = ("info", "warning", "critical")
    return {a.kind for a in result.anomalies
            if order.index(a.severity) >= order.index(at_least)}


__all__ = ["Passes", "kinds", "replace"]
