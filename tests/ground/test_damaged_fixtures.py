"""Every timeline fixture (``fixtures/damaged``, written by ``make fixtures`` in all six formats)
replays with exactly the one anomaly its damage should raise above info, or none where the
damage is repaired or dropped in decoding (a corrupt field, a duplicate, a late frame) or is no
damage at all (the SCLK wrap)."""

from __future__ import annotations

import pytest

from fixtures.regenerate import DAMAGED, REPLAY, TIMELINE_DAMAGE
from sdanc_ground.ground.replay import replay
from sdanc_ground.telemetry.stream import FORMATS

EXPECTED = {"gap": ["telemetry_gap"], "clock_step": ["clock_jump"],
            "seq_jump": ["sequence_jump"], "sclk_wrap": [], "corrupt_sclk": [],
            "corrupt_seq": [], "dup_swap": []}


def test_every_case_has_its_expectation() -> None:
    assert set(EXPECTED) == set(TIMELINE_DAMAGE)


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("case", TIMELINE_DAMAGE)
def test_timeline_fixture_raises_its_one_kind(tmp_path, case, fmt) -> None:
    # a CAN log carries no parameter load: the fixture scenario's, as an operator would pass it
    params = None if fmt == "mcap" else REPLAY / "scenario.toml"
    result = replay(DAMAGED / f"{case}.{fmt}", tmp_path, params_file=params)
    loud = [a for a in result.anomalies if a.severity != "info"]
    assert [a.kind for a in loud] == EXPECTED[case], [(a.kind, a.t_start, a.summary)
                                                      for a in loud]
