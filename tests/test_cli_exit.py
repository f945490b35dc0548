"""The console script's exit (``cli.main.run``): it skips the interpreter's teardown, and loses
nothing by it: every line printed arrives (through a pipe, whose buffer a skipped flush would
lose), the exit code is the command's, and a process with another thread still running exits
normally."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

from click.testing import CliRunner

from sdanc_ground.cli.main import cli

RUN = "from sdanc_ground.cli.main import run; run()"
ROOT = Path(__file__).resolve().parents[1]


def _script(*args: str, code: str = RUN) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)


def test_every_line_arrives_and_the_exit_code_is_the_commands() -> None:
    want = CliRunner().invoke(cli, ["detectors"])
    got = _script("detectors")
    assert got.returncode == want.exit_code == 0
    assert got.stdout == want.output and len(got.stdout.splitlines()) > 20


def test_usage_and_unreadable_codes_survive_the_fast_exit(tmp_path) -> None:
    usage = _script("replay", str(tmp_path / "none.mcap"), "--bogus")
    assert usage.returncode == 2 and usage.stderr.count("\n") == 1
    unreadable = tmp_path / "junk.mcap"
    unreadable.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 64)
    gone = _script("inspect", str(unreadable))
    assert gone.returncode == 3 and gone.stderr.startswith("sdanc-ground: error: ")


def test_a_process_with_another_thread_exits_normally() -> None:
    """A thread still running at the end: the normal exit waits for it (its output arrives)."""
    code = textwrap.dedent("""
        import threading, time, sys
        def late():
            time.sleep(0.5)
            print("the thread finished", flush=True)
        threading.Thread(target=late).start()
        from sdanc_ground.cli.main import run
        run()
    """)
    got = _script("scenarios", code=code)
    assert got.returncode == 0
    assert got.stdout.rstrip().endswith("the thread finished")


def test_closed_or_full_streams_exit_as_a_normal_exit_does() -> None:
    """stdout or stderr closed at the start (a daemon's), or stdout on a full disk: the codes of
    the plain ``cli`` (0 done, 2 usage; 120 where Python cannot flush stdout at exit), never a
    crash of the exit itself (which read as 1, the anomalies code)."""
    plain = "from sdanc_ground.cli.main import cli; cli()"
    cases = [(["detectors"], "stdout"), (["replay", "--bogus"], "stderr"),
             (["scenarios"], "stderr")]
    for args, closed in cases:
        fd = 1 if closed == "stdout" else 2
        codes = []
        for code in (RUN, plain):
            got = subprocess.run([sys.executable, "-c", code, *args], cwd=ROOT, timeout=120,
                                 stdout=subprocess.DEVNULL if fd == 2 else None,
                                 stderr=subprocess.DEVNULL if fd == 1 else None,
                                 preexec_fn=lambda fd=fd: os.close(fd))
            codes.append(got.returncode)
        assert codes[0] == codes[1] and codes[0] in (0, 2), (args, closed, codes)
    full = subprocess.run(f"{sys.executable} -c '{RUN}' campaigns > /dev/full", shell=True,
                          cwd=ROOT, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONUNBUFFERED": ""})
    assert full.returncode == 120 and "Traceback" not in full.stderr
