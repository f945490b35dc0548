"""A CAN log's frames re-encoded for reconstruction.mcap by a worker once the pass is assembled
(``products.start_telemetry``), with the replay's frames released meanwhile: in a fresh process
(where the workers fork), the file carries every decoded frame, and where the worker fails the
input is decoded again for it. No hidden file is left in the output directory."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader

from sdanc_ground.telemetry.stream import open_stream

ROOT = Path(__file__).resolve().parents[2]
BLF = ROOT / "fixtures" / "golden" / "run.blf"
PARAMS = ROOT / "fixtures" / "replay" / "scenario.toml"


def _replay_fresh(out: Path, fail_in_worker: bool) -> None:
    body = f"""
        import os
        from pathlib import Path
        from sdanc_ground.ground import products
        from sdanc_ground.ground.replay import replay
        parent = os.getpid()
        real = products.write_telemetry

        def flaky(path, recording):
            if {fail_in_worker!r} and os.getpid() != parent:
                raise OSError("the worker's disk is full")
            assert os.getpid() != parent or not {fail_in_worker!r} or len(recording) > 0
            real(path, recording)

        products.write_telemetry = flaky
        result = replay(Path({str(BLF)!r}), Path({str(out)!r}),
                        params_file=Path({str(PARAMS)!r}))
        assert len(result.recording) == 0  # the frames were released here
    """
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(body)], capture_output=True,
                          text=True, timeout=600, cwd=ROOT)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("fail_in_worker", [False, True])
def test_the_telemetry_copy_carries_every_decoded_frame(tmp_path, fail_in_worker):
    out = tmp_path / "out"
    _replay_fresh(out, fail_in_worker)
    with open(out / "reconstruction.mcap", "rb") as f:
        counts = Counter(c.topic for _, c, _ in make_reader(f).iter_messages())
    decoded = open_stream(BLF).report.frames_by_kind
    assert {k: counts[f"/sdanc/{k}"] for k in decoded} == decoded
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]
