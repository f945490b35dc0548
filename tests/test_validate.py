"""The paper's table: every row passes, as `sdanc-ground validate --json` prints it."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from sdanc_ground.cli.main import cli


@pytest.mark.slow
def test_validate_every_row_passes(tmp_path):
    result = CliRunner().invoke(cli, ["validate", "--json", "--out", str(tmp_path)])
    rows = json.loads(result.output)
    assert [r["id"] for r in rows] == list(range(1, 10))
    for r in rows:
        assert set(r) == {"id", "claim", "paper", "measured", "passed"}
    failing = [f"{r['id']}: {r['measured']}" for r in rows if not r["passed"]]
    assert not failing, failing
    assert result.exit_code == 0
    figures = sorted(p.name for p in tmp_path.glob("*.png"))
    assert len(figures) == 8 and "fig4_transverse_high_spin.png" in figures
