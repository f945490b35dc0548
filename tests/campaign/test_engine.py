"""Campaigns on a real Dask cluster: the table whatever the workers, killed workers, failed runs,
reruns of one run, Ctrl-C and --resume, the report, replay-batch."""

from __future__ import annotations

import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner
from distributed import Client
from markupsafe import escape

from sdanc_ground.campaign.batch import run_batch
from sdanc_ground.campaign.campaign import run_campaign
from sdanc_ground.campaign.run import column_types, run_task
from sdanc_ground.campaign.spec import plan
from sdanc_ground.campaign.store import RowStore
from sdanc_ground.cli.main import cli
from sdanc_ground.errors import UsageError

from .conftest import TINY_SETS, comparable, tiny_spec


def serial_table(spec, tmp_path: Path) -> pd.DataFrame:
    """The reference: every run executed here, in reverse order, without Dask."""
    store = RowStore(tmp_path / "serial", column_types(spec))
    for i in reversed(range(spec.total_runs)):
        store.write(run_task(spec, i, str(tmp_path / "serial")))
    return store.compact()


def kill_one_worker_after_first_row(scheduler: str):
    """An on_row hook that SIGKILLs one worker process (by its pid) when the first row lands."""
    state = {"killed": None}

    def hook(row) -> None:
        if state["killed"] is None:
            with Client(scheduler, timeout="10s") as c:
                pids = c.run(os.getpid)
            victim = sorted(pids.values())[0]
            os.kill(victim, signal.SIGKILL)
            state["killed"] = victim

    return hook, state


def test_table_is_the_same_whatever_the_workers_and_a_killed_worker_loses_nothing(
        cluster, tmp_path) -> None:
    spec = tiny_spec(runs=3)
    hook, state = kill_one_worker_after_first_row(cluster.scheduler_address)
    result = run_campaign(spec, tmp_path / "c", scheduler=cluster.scheduler_address, on_row=hook)
    assert state["killed"] is not None
    table = result.table
    assert table["index"].tolist() == list(range(6)) and (table["status"] == "ok").all()
    assert result.ran == 6
    pd.testing.assert_frame_equal(comparable(table), comparable(serial_table(spec, tmp_path)))
    saved = pd.read_parquet(tmp_path / "c" / "runs.parquet")
    pd.testing.assert_frame_equal(comparable(saved), comparable(table))


def _maybe_spec(sets):
    """The tiny spec with ``sets``, or None where its first runs are refused up front."""
    try:
        return tiny_spec(2, *sets)
    except UsageError:
        return None


def test_a_run_that_raises_is_a_failed_row_and_the_campaign_goes_on(cluster, tmp_path) -> None:
    bad = 'dispersions.initial.nutation_deg={dist="choice", values=[3.0, 3.0, -1.0]}'
    spec = next(s for s in map(_maybe_spec, [(bad, f"seed={k}") for k in range(50)])
                if s is not None
                and any(plan(s, i).values["initial.nutation_deg"] < 0 for i in (2, 3)))
    result = run_campaign(spec, tmp_path / "c", scheduler=cluster.scheduler_address)
    table = result.table.set_index("index")
    failed = table[table["status"] == "failed"]
    assert len(failed) >= 1 and (table["status"] == "ok").sum() >= 2
    assert failed["error"].str.contains("initial.nutation_deg").all()
    assert failed["seed"].tolist() == [plan(spec, i).seed for i in failed.index]
    assert failed["stable"].isna().all()
    html = result.report_path.read_text()
    for i, r in failed.iterrows():
        assert f"--run {i} --out run-{i:06d}" in r["rerun"]
        assert str(escape(r["rerun"])) in html


def test_rerun_command_reproduces_a_run_byte_for_byte(cluster, tmp_path) -> None:
    spec = tiny_spec(1, 'keep="all"')
    result = run_campaign(spec, tmp_path / "c", scheduler=cluster.scheduler_address)
    row = result.table.iloc[1]
    kept = tmp_path / "c" / "runs" / "run-000001"
    args = shlex.split(row["rerun"])
    assert args[:3] == ["sdanc-ground", "campaign", "stability-margin"]
    out = tmp_path / "alone"
    rerun = [*args[3:-1], str(out)]
    res = CliRunner().invoke(cli, ["campaign", "stability-margin", *rerun])
    assert res.exit_code == 0, res.output
    files = ["truth.csv", "onboard.csv", "scenario.toml", "telemetry.mcap",
             "replay/reconstruction.csv", "replay/reconstruction.parquet"]
    for name in files:
        assert (out / name).read_bytes() == (kept / name).read_bytes(), name
    assert (tmp_path / "c" / "runs" / "run-000000" / "replay" / "report.html").exists()


def test_report_escapes_and_shows_the_margin(cluster, tmp_path) -> None:
    spec = tiny_spec(2, 'name="<b>margin</b>"')
    result = run_campaign(spec, tmp_path / "c", scheduler=cluster.scheduler_address)
    html = result.report_path.read_text()
    assert "&lt;b&gt;margin&lt;/b&gt;" in html and "<b>margin" not in html
    assert "<script" not in html and 'src="http' not in html
    assert html.count("data:image/png;base64,") == 3
    assert "P(stable) vs dissipated power" in html and "2.8 W" in html and "2.5 W" in html


FIRST_ROW_WAIT_S = 900.0
"""How long the first row of a 1-worker campaign may take (s): seconds on an idle machine,
minutes on a shared one (cluster start, the worker's imports, a 6 s run at a few % of a core)."""


SLOW_STEP_S = 1800.0
"""Bound on each later step (s): the report after Ctrl-C, the --resume of the other runs."""


def _has_a_row(log: Path) -> bool:
    return log.exists() and b"\n" in log.read_bytes()


SIGINT_RUNS = 10
"""Runs per power in the Ctrl-C test: 20 runs of about a second, so that the campaign cannot
finish between the first row and the signal even when a loaded machine delivers the rows in
one late batch (``as_completed`` batches)."""


def _as_from_a_terminal() -> None:
    """In the child, before it runs: SIGINT as a terminal gives it. A suite started in the
    background by a non-interactive shell (``make test &``) hands its children SIGINT ignored,
    and Python then installs no KeyboardInterrupt for it: the signal would do nothing."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_sigint_keeps_finished_rows_and_resume_completes(tmp_path) -> None:
    out = tmp_path / "c"
    cmd = [str(Path(sys.executable).parent / "sdanc-ground")]
    args = ["campaign", "stability-margin", "--out", str(out), "--runs", str(SIGINT_RUNS),
            "--workers", "1",
            "--quiet", *sum((["--set", s] for s in TINY_SETS), [])]
    proc = subprocess.Popen([*cmd, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=_as_from_a_terminal)
    deadline = time.monotonic() + FIRST_ROW_WAIT_S
    while time.monotonic() < deadline and not _has_a_row(out / "runs.jsonl"):
        time.sleep(0.2)
    assert _has_a_row(out / "runs.jsonl"), "no row within the wait: nothing to keep on Ctrl-C"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=SLOW_STEP_S)
    assert proc.returncode == 130, err.decode()
    assert b"--resume" in err
    kept = pd.read_parquet(out / "runs.parquet")
    assert 1 <= len(kept) < 2 * SIGINT_RUNS
    res = subprocess.run([*cmd, *args, "--resume"], capture_output=True, timeout=SLOW_STEP_S)
    assert res.returncode == 0, res.stderr.decode()
    table = pd.read_parquet(out / "runs.parquet")
    assert table["index"].tolist() == list(range(2 * SIGINT_RUNS))
    assert (table["status"] == "ok").all()
    pd.testing.assert_frame_equal(
        comparable(table[table["index"].isin(kept["index"])]), comparable(kept))
    again = subprocess.run([*cmd, *args], capture_output=True, timeout=SLOW_STEP_S)
    assert again.returncode == 2 and b"--resume" in again.stderr


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_scheduler_and_two_worker_processes_one_killed(tmp_path) -> None:
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    bin_dir = Path(sys.executable).parent
    procs = [subprocess.Popen([str(bin_dir / "dask"), "scheduler", "--host", "127.0.0.1",
                               "--port", str(port), "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(bin_dir / "dask"), "worker", address, "--nthreads", "1", "--no-nanny",
                 "--no-dashboard", "--host", "127.0.0.1"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(address, timeout=f"{SLOW_STEP_S}s") as c:
            c.wait_for_workers(2, timeout=SLOW_STEP_S)
        spec = tiny_spec(runs=3)
        workers = procs[1:]

        def hook(row) -> None:
            if workers[0].poll() is None:
                workers[0].kill()

        result = run_campaign(spec, tmp_path / "c", scheduler=address, on_row=hook)
        assert workers[0].poll() is not None
        table = result.table
        assert table["index"].tolist() == list(range(6)) and (table["status"] == "ok").all()
        assert table["worker"].nunique() >= 1
        pd.testing.assert_frame_equal(comparable(table),
                                      comparable(serial_table(spec, tmp_path)))
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait()


def test_replay_batch_one_row_per_recording(cluster, tmp_path) -> None:
    golden = Path(__file__).parents[2] / "fixtures" / "golden"
    bad = tmp_path / "junk.mcap"
    bad.write_bytes(b"not a recording")
    inputs = [golden / "run.mcap", golden / "run.blf", bad]
    result = run_batch(inputs, tmp_path / "b", scheduler=cluster.scheduler_address)
    t = result.table
    assert t["index"].tolist() == [0, 1, 2]
    assert t["status"].tolist() == ["ok", "ok", "failed"]
    assert t.loc[0, "frames_kept"] > 0 and t.loc[1, "format"] == "blf"
    assert t.loc[2, "error"] != ""
    html = result.report_path.read_text()
    assert 'href="0000-run/report.html"' in html and (tmp_path / "b" / "0000-run" /
                                                     "report.html").exists()
