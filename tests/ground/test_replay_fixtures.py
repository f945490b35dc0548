"""The replay of the golden recordings reproduces fixtures/replay/ (run `make fixtures` after an
intended change)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fixtures.regenerate import REPLAY, REPLAYS, ROOT, _key
from sdanc_ground.ground.replay import replay

from .helpers import assert_same_reconstruction


@pytest.mark.parametrize("name", sorted(REPLAYS))
def test_replay_reproduces_the_fixture(name, tmp_path):
    params = REPLAY / "scenario.toml" if REPLAYS[name] else None
    replay(ROOT / name, tmp_path, params_file=params)
    assert_same_reconstruction(tmp_path / "reconstruction.csv",
                               REPLAY / f"{_key(name)}.reconstruction.csv")
    doc = json.loads((tmp_path / "anomalies.json").read_text())
    expected = json.loads((REPLAY / f"{_key(name)}.anomalies.json").read_text())
    doc["input"] = expected["input"]
    doc["decode"]["source"] = expected["decode"]["source"]
    assert doc == expected


def test_fixture_replays_are_what_the_manifest_says():
    manifest = json.loads((ROOT / "manifest.json").read_text())
    for name in REPLAYS:
        doc = json.loads((REPLAY / f"{_key(name)}.anomalies.json").read_text())
        kinds = sorted({a["kind"] for a in doc["anomalies"]})
        assert manifest["files"][f"replay/{_key(name)}"]["anomalies"] == kinds
    assert Path(REPLAY / "scenario.toml").is_file()
