"""Forked workers with real processes: they die with their parent (SIGKILL included), and a
stalled worker is timed out and its job rerun in-process with the same result."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

GONE_WITHIN_S = 5.0  # generous on a loaded 2-core machine; the kernel signal is immediate
pytestmark = pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="forking needs two cores")


def _table(n: int) -> np.ndarray:
    return np.sin(np.arange(n, dtype=float)) * 1e3


def _stalls_in_worker(caller: int, n: int) -> np.ndarray:
    if os.getpid() != caller:
        time.sleep(120.0)
    return _table(n)


def _fails(x: int) -> int:
    raise ValueError(f"bad {x}")


def _gone(pid: int) -> bool:
    """True when ``pid`` no longer runs (absent, or a zombie nobody reaped yet)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return True
    return stat.rsplit(")", 1)[1].split()[0] in ("Z", "X")


def _wait_gone(pid: int) -> bool:
    deadline = time.monotonic() + GONE_WITHIN_S
    while time.monotonic() < deadline:
        if _gone(pid):
            return True
        time.sleep(0.05)
    return False


def _run_fresh(body: str) -> None:
    """Run ``body`` in a fresh single-threaded interpreter (``beside`` refuses to fork from a
    process with threads, as the suite's process has after the Dask tests); it must exit 0."""
    prelude = """
        import os, time
        import numpy as np
        from sdanc_ground.parallel import beside
        from tests.test_parallel import _fails, _gone, _stalls_in_worker, _table
    """
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(prelude) + textwrap.dedent(body)],
                          capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).resolve().parents[1])
    assert done.returncode == 0, done.stderr


def test_worker_result_equals_in_process() -> None:
    _run_fresh("""
        job = beside(_table, 100_000, timeout_s=60.0)
        assert job is not None
        got = job.result()
        assert job.ran_in_worker
        np.testing.assert_array_equal(got, _table(100_000))
    """)


def test_stalled_worker_is_killed_and_job_rerun_here() -> None:
    _run_fresh("""
        t0 = time.monotonic()
        job = beside(_stalls_in_worker, os.getpid(), 5000, timeout_s=0.5)
        got = job.result()
        assert time.monotonic() - t0 < 30.0
        assert not job.ran_in_worker
        np.testing.assert_array_equal(got, _table(5000))
        assert _gone(job.pid)
    """)


def test_a_failing_job_fails_in_the_caller() -> None:
    _run_fresh("""
        job = beside(_fails, 7, timeout_s=30.0)
        try:
            job.result()
        except ValueError as exc:
            assert "bad 7" in str(exc)
        else:
            raise AssertionError("the job's error did not reach the caller")
    """)


def test_beside_refuses_to_fork_a_threaded_process() -> None:
    _run_fresh("""
        import threading
        stop = threading.Event()
        threading.Thread(target=stop.wait, daemon=True).start()
        assert beside(_table, 10, timeout_s=5.0) is None
        stop.set()
    """)


def test_ahead_runs_the_job_here_where_no_worker_can_be_forked() -> None:
    """``ahead`` is ``beside`` or, in a process with threads, the job run here on ``result``:
    the same value either way."""
    _run_fresh("""
        import threading
        from sdanc_ground.parallel import Here, ahead
        forked = ahead(_table, 10, timeout_s=30.0)
        assert np.array_equal(forked.result(), _table(10)) and forked.ran_in_worker
        stop = threading.Event()
        threading.Thread(target=stop.wait, daemon=True).start()
        here = ahead(_table, 10, timeout_s=30.0)
        assert isinstance(here, Here)
        assert np.array_equal(here.result(), _table(10)) and not here.ran_in_worker
        stop.set()
    """)


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="needs CPU affinity (Linux)")
def test_beside_does_not_fork_onto_a_single_allowed_core() -> None:
    """A process pinned to one core (as in a container limited to one of the machine's cores)
    runs the job itself: a worker would only share that core."""
    _run_fresh("""
        from sdanc_ground.parallel import usable_cores
        assert os.cpu_count() >= 2
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
        assert usable_cores() == 1
        assert beside(_table, 10, timeout_s=5.0) is None
    """)


def _orphan_check(script: str) -> None:
    """Run ``script`` as a parent that prints its worker's pid; SIGKILL it; the worker must go."""
    parent = subprocess.Popen([sys.executable, "-c", textwrap.dedent(script)],
                              stdout=subprocess.PIPE, text=True)
    try:
        line = parent.stdout.readline().strip()
        assert line.isdigit(), f"parent printed {line!r}"
        worker = int(line)
        assert not _gone(worker)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=30)
        assert _wait_gone(worker), f"worker {worker} outlived its killed parent"
    finally:
        parent.kill()
        parent.wait()


def test_beside_worker_dies_with_its_sigkilled_parent() -> None:
    _orphan_check("""
        import time
        from sdanc_ground.parallel import beside
        job = beside(time.sleep, 120, timeout_s=300)
        print(job.pid, flush=True)
        time.sleep(120)
    """)


def test_pool_worker_dies_with_its_sigkilled_parent() -> None:
    _orphan_check("""
        import os, time
        from sdanc_ground.parallel import fork_pool
        pool = fork_pool(1)
        print(pool.submit(os.getpid).result(), flush=True)
        time.sleep(120)
    """)


def test_watchdog_ends_an_orphan_without_the_kernel_signal() -> None:
    _orphan_check("""
        import os, time
        from sdanc_ground.parallel import watch_parent
        parent = os.getpid()
        pid = os.fork()
        if pid == 0:
            watch_parent(parent, 0.05)
            time.sleep(120)
            os._exit(0)
        print(pid, flush=True)
        time.sleep(120)
    """)


def _scaled(n: int, receive) -> np.ndarray:
    return _table(n) * receive()


def _dies_in_worker(caller: int, n: int, receive) -> np.ndarray:
    if os.getpid() != caller:
        os._exit(3)
    return _table(n) * receive()


def test_fed_worker_takes_its_late_value() -> None:
    _run_fresh("""
        from sdanc_ground.parallel import beside_fed
        from tests.test_parallel import _scaled
        job = beside_fed(_scaled, 50_000, timeout_s=60.0)
        time.sleep(0.2)  # the worker waits for its value meanwhile
        job.send(3.0)
        got = job.result()
        assert job.ran_in_worker
        np.testing.assert_array_equal(got, _table(50_000) * 3.0)
    """)


def test_fed_job_whose_worker_dies_is_rerun_here_with_the_sent_value() -> None:
    _run_fresh("""
        from sdanc_ground.parallel import beside_fed
        from tests.test_parallel import _dies_in_worker
        job = beside_fed(_dies_in_worker, os.getpid(), 1000, timeout_s=60.0)
        time.sleep(0.2)
        job.send(2.0)  # the worker is gone: no broken pipe reaches the caller
        got = job.result()
        assert not job.ran_in_worker
        np.testing.assert_array_equal(got, _table(1000) * 2.0)
    """)


def _two_values(n: int, receive) -> np.ndarray:
    """A fed job that takes a table, then a scale."""
    table = receive()
    return table[:n] * receive()


def _never_reads(caller: int, receive) -> float:
    """In a worker: never takes its value; here: sums it."""
    if os.getpid() != caller:
        time.sleep(600)
    return float(receive().sum())


def test_fed_worker_takes_several_values_in_order() -> None:
    """A table of 4 MB (out of band through the pipe), then a scale; rerun here with the same
    values in the same order when no worker runs it (the one-core path)."""
    _run_fresh("""
        from sdanc_ground.parallel import Beside, beside_fed
        from tests.test_parallel import _two_values
        job = beside_fed(_two_values, 1000, timeout_s=60.0)
        job.send(_table(500_000))
        job.send(0.5)
        got = job.result()
        assert job.ran_in_worker
        np.testing.assert_array_equal(got, _table(1000) * 0.5)
        here = Beside(_two_values, (1000,), 60.0, fed=True)
        here._sent = [_table(2000), 2.0]
        (receive,) = here._local_receive()
        np.testing.assert_array_equal(_two_values(1000, receive), _table(1000) * 2.0)
        try:
            receive()
        except RuntimeError as err:
            assert "never sent" in str(err)
        else:
            raise AssertionError("a third value was given")
        here.cancel()
    """)


def test_a_fed_worker_that_stops_reading_does_not_hang_the_sender() -> None:
    """32 MB sent to a worker that never reads: the pipe fills, the send gives up after the
    timeout, the worker is killed and the job rerun here (where it reads what was sent)."""
    _run_fresh("""
        from sdanc_ground.parallel import beside_fed
        from tests.test_parallel import _never_reads
        job = beside_fed(_never_reads, os.getpid(), timeout_s=1.0)
        t0 = time.monotonic()
        job.send(_table(4_000_000))
        assert time.monotonic() - t0 < 30.0
        assert job.result() == float(_table(4_000_000).sum())
        assert not job.ran_in_worker
    """)


def test_cancel_kills_a_fed_worker_that_waits() -> None:
    _run_fresh("""
        from sdanc_ground.parallel import beside_fed
        from tests.test_parallel import _scaled
        job = beside_fed(_scaled, 10, timeout_s=60.0)
        job.cancel()
        assert _gone(job.pid)
        job.cancel()  # twice is harmless
    """)


def _mixed(n: int) -> dict:
    a = np.arange(4 * n, dtype=np.int64).reshape(n, 4)
    return {"strided": a[:, 1], "bools": a[:, 0] % 3 == 0, "text": "x" * n, "empty": a[:0],
            "nested": [a.T, (1.5, None)], "f32": a.astype(np.float32)}


def test_worker_results_of_every_shape_come_back_whole() -> None:
    """Arrays travel out of band (contiguous ones) or in the pickle (strided, empty): all equal."""
    _run_fresh("""
        from tests.test_parallel import _mixed
        job = beside(_mixed, 300_000, timeout_s=60.0)
        got, want = job.result(), _mixed(300_000)
        assert job.ran_in_worker
        assert got.keys() == want.keys() and got["text"] == want["text"]
        for key in ("strided", "bools", "empty", "f32"):
            assert got[key].dtype == want[key].dtype
            np.testing.assert_array_equal(got[key], want[key])
        np.testing.assert_array_equal(got["nested"][0], want["nested"][0])
        assert got["nested"][1] == want["nested"][1]
        got["f32"][0] = 7  # the arrays are the caller's own, writable
    """)
