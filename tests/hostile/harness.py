"""Run one ``sdanc-ground`` command the way a user would, in a fresh process, with bounds.

The child gets an address-space limit (``RLIMIT_AS``, set before it execs) and its own session
(so a shell line and everything it started are killed together on a timeout). It is reaped with
``os.wait4``, whose resource usage is that one child's (and its waited-for descendants'), so
the peak RSS measured is the command's even when several cases run side by side.

The child is started by a small launcher process (this module run as a script), never forked
from the test process itself: Linux carries a process's RSS high-water mark across fork and
exec into the child's ``ru_maxrss``, so a child forked from a pytest process that has grown to
800 MB would report 800 MB whatever it did. The launcher, a bare interpreter, adds ~10 MB.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

AS_LIMIT_BYTES = 3 << 30
"""Address space of a case's process: numpy, pyarrow and matplotlib map ~1.5 GiB of virtual
memory they never touch; a decompression bomb inflated whole needs far more."""
POLL_S = 0.02  # how often a running case is checked for its exit


def command() -> list[str]:
    """The installed console script beside this interpreter, else the module through it."""
    script = Path(sys.executable).with_name("sdanc-ground")
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "from sdanc_ground.cli.main import run; run()"]


@dataclass(frozen=True)
class Outcome:
    """What one bounded run did: exit code (None when timed out), output and peak RSS (MiB)."""

    exit_code: int | None
    stdout: str
    stderr: str
    peak_rss_mb: float
    seconds: float

    @property
    def timed_out(self) -> bool:
        return self.exit_code is None


def _limit_address_space() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (AS_LIMIT_BYTES, AS_LIMIT_BYTES))


def run_bounded(argv: list[str], timeout_s: float, cwd: Path, shell: bool = False) -> Outcome:
    """Run ``argv`` (or the bash line ``argv[0]`` when ``shell``) with the limits above, through
    the launcher (see the module doc)."""
    request = json.dumps({"argv": argv, "timeout_s": timeout_s, "cwd": str(cwd), "shell": shell})
    done = subprocess.run([sys.executable, __file__, request], capture_output=True,
                          timeout=timeout_s + 60.0, stdin=subprocess.DEVNULL)
    if done.returncode != 0:
        raise RuntimeError(f"hostile launcher failed: {done.stderr.decode(errors='replace')}")
    return Outcome(**json.loads(done.stdout))


def _run_here(argv: list[str], timeout_s: float, cwd: Path, shell: bool = False) -> Outcome:
    """The launcher's part: start the case, reap it with ``wait4``, measure it."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg",
               PYTHONDONTWRITEBYTECODE="1")
    args = ["bash", "-c", argv[0]] if shell else argv
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t0 = time.monotonic()
        proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                                cwd=cwd, env=env, start_new_session=True,
                                preexec_fn=_limit_address_space)
        code, rusage = _wait(proc.pid, t0 + timeout_s)
        proc.returncode = -1 if code is None else code  # reaped here, not by Popen
        seconds = time.monotonic() - t0
        out.seek(0)
        err.seek(0)
        stdout = out.read().decode("utf-8", "replace")
        stderr = err.read().decode("utf-8", "replace")
    return Outcome(code, stdout, stderr, rusage.ru_maxrss / 1024.0, seconds)


def _wait(pid: int, deadline: float) -> tuple[int | None, resource.struct_rusage]:
    """Reap ``pid`` by ``deadline``; past it, kill its whole session and return None."""
    while time.monotonic() < deadline:
        done, status, rusage = os.wait4(pid, os.WNOHANG)
        if done:
            _kill_session(pid)  # a shell line's leftovers (a FIFO writer) go with it
            return os.waitstatus_to_exitcode(status), rusage
        time.sleep(POLL_S)
    _kill_session(pid)
    _, _, rusage = os.wait4(pid, 0)
    return None, rusage


def _kill_session(pid: int) -> None:
    try:
        os.killpg(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


if __name__ == "__main__":  # the launcher: one case, its Outcome as JSON on stdout
    req = json.loads(sys.argv[1])
    outcome = _run_here(req["argv"], req["timeout_s"], Path(req["cwd"]), req["shell"])
    sys.stdout.write(json.dumps(outcome.__dict__))
