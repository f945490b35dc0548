"""The decode started ahead of the analysis imports (``ground/decode_ahead``): a real forked
worker gives the recording the replay's own decode gives, its errors reach the caller as they
would, and inputs over the cap are left to the replay."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from sdanc_ground.ground.decode_ahead import decode_ahead
from sdanc_ground.ground.estimator_settings import WorkerSettings

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "fixtures" / "golden"


def _run_fresh(body: str) -> None:
    """``body`` in a fresh single-threaded interpreter (forking is refused in a process with
    threads, as the suite's may have); it must exit 0."""
    prelude = """
        import numpy as np
        from pathlib import Path
        from sdanc_ground.errors import InputUnreadableError
        from sdanc_ground.ground.decode_ahead import decode_ahead
        from sdanc_ground.telemetry.stream import open_stream
    """
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(prelude) + textwrap.dedent(body)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("name", ["run.mcap", "run.blf"])
def test_the_worker_decodes_what_open_stream_decodes(name):
    _run_fresh(f"""
        path = Path({str(GOLDEN / name)!r})
        wait = decode_ahead(path, None)
        assert wait is not None
        got, want = wait(), open_stream(path)
        assert got.report == want.report and got.metadata == want.metadata
        assert np.array_equal(got.columns.kinds, want.columns.kinds)
        for kind, fields in want.columns.fields.items():
            for field, values in fields.items():
                assert np.array_equal(got.columns.fields[kind][field], values), (kind, field)
        assert np.array_equal(got.columns.log_times_ns, want.columns.log_times_ns)
    """)


def test_an_unreadable_input_raises_its_own_error_in_the_caller(tmp_path):
    bad = tmp_path / "garbage.mcap"
    bad.write_bytes(b"not an mcap at all" * 100)
    _run_fresh(f"""
        wait = decode_ahead(Path({str(bad)!r}), None)
        assert wait is not None
        try:
            wait()
        except InputUnreadableError as exc:
            assert "no frame could be decoded" in str(exc)
        else:
            raise AssertionError("the decode error did not reach the caller")
    """)


def test_inputs_over_the_cap_and_non_files_are_left_to_the_replay(tmp_path):
    capped = WorkerSettings(decode_ahead_max_mb=0.0)
    assert decode_ahead(GOLDEN / "run.mcap", None, capped) is None
    assert decode_ahead(tmp_path / "missing.mcap", None) is None
    assert decode_ahead(tmp_path, None) is None  # a directory
