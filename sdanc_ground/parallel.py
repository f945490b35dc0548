"""Forked worker processes for the two places that use both cores (replay, validate).

Forking is cheap (no re-import) but unsafe in a process that runs other threads: a lock held by
one of them at the fork stays held in the child forever. ``fork_pool`` and ``beside`` therefore
fork only on a multi-core machine, in a process with a single thread; callers run sequentially
otherwise, with identical results.

A worker can never be orphaned: it asks the kernel to kill it when its parent dies (Linux
``PR_SET_PDEATHSIG``, which also covers a SIGKILL of the parent) and, as a fallback where that is
unavailable, a watchdog thread polls the parent's pid. A worker that stalls is killed after a
timeout and its job rerun in the caller's process; the job is a pure function, so the result is
the same.
"""

from __future__ import annotations

import ctypes
import os
import pickle
import select
import signal
import struct
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from multiprocessing import get_context
from typing import Any

PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>
WATCHDOG_PERIOD_S = 0.5  # how often the fallback watchdog looks for its parent; a dead parent's
# worker lingers at most this long
READ_BLOCK = 1 << 20  # bytes read from a worker's result pipe at a time
_HEAD = struct.Struct("<2sQQ")  # a result's head: b"ok", pickle length, out-of-band buffers


def fork_pool(workers: int) -> ProcessPoolExecutor | None:
    """A pool of ``workers`` forked processes that die with this one, or None where forking is
    unsafe or pointless."""
    if not _can_fork(workers):
        return None
    return ProcessPoolExecutor(workers, mp_context=get_context("fork"),
                               initializer=die_with_parent, initargs=(os.getpid(),))


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity, where the system tells it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _can_fork(workers: int) -> bool:
    """Forking pays only with a second core this process may run on (its affinity, not the
    machine's count: a container pinned to one core of many gains nothing), and is safe only
    from a process without threads."""
    return workers >= 1 and usable_cores() >= 2 and threading.active_count() == 1


def die_with_parent(parent_pid: int) -> None:
    """In a child: exit when ``parent_pid`` dies (kernel signal on Linux, watchdog elsewhere)."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0:
            if os.getppid() != parent_pid:  # the parent died before the request took effect
                os._exit(1)
            return
    watch_parent(parent_pid, WATCHDOG_PERIOD_S)


def watch_parent(parent_pid: int, period_s: float) -> threading.Thread:
    """Start a daemon thread that ends this process once its parent is no longer ``parent_pid``
    (an orphan is re-parented to init or a subreaper), checking every ``period_s`` seconds."""

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(period_s)
        os._exit(1)

    thread = threading.Thread(target=watch, name="parent-watchdog", daemon=True)
    thread.start()
    return thread


class Beside:
    """One job running in a forked worker while the caller does other work.

    ``result()`` returns the worker's value; if the worker sends nothing for ``timeout_s`` seconds
    (counted from its start or the last value given it, then from each block it sends: a
    stall), or dies, it is killed and the job is rerun here: same function, same arguments (and
    the values sent), same result. ``ran_in_worker`` tells afterwards which happened.
    """

    def __init__(self, fn: Callable[..., Any], args: tuple, timeout_s: float,
                 fed: bool = False) -> None:
        self.fn, self.args, self.timeout_s = fn, args, timeout_s
        self.ran_in_worker = False
        self._sent: list[Any] = []
        self._fed = fed
        self._reaped = False
        parent = os.getpid()
        read_fd, write_fd = os.pipe()
        inbox, self._outbox = os.pipe() if fed else (-1, -1)
        pid = os.fork()
        if pid == 0:  # the worker
            os.close(read_fd)
            if fed:
                os.close(self._outbox)
                args = (*args, partial(_read_value, inbox))
            _worker(parent, write_fd, fn, args)
        os.close(write_fd)
        if fed:
            os.close(inbox)
        self.pid, self._fd = pid, read_fd
        self._started = time.monotonic()

    def send(self, value: Any) -> None:
        """Give a fed job (``beside_fed``) the next value its ``receive()`` waits for. Arrays go
        out of band (``_send``): the worker's copy is made by the pipe, not by a pickle."""
        self._sent.append(value)
        if self._outbox < 0:  # the worker died or stalled before: ``result`` runs the job here
            return
        os.set_blocking(self._outbox, False)  # a worker that stops reading must not hang us
        try:
            delivered = self._write_all(_message(value))
        except BrokenPipeError:  # it died now
            delivered = False
        if not delivered:
            os.close(self._outbox)
            self._outbox = -1
        self._started = time.monotonic()  # its silence counts from the work it was given

    def _write_all(self, parts: list[Any]) -> bool:
        """Write ``parts`` into the worker's inbox; False (the worker killed) when it takes
        nothing for ``timeout_s``."""
        for part in parts:
            view = memoryview(part).cast("B")
            while view:
                if not select.select([], [self._outbox], [], self.timeout_s)[1]:
                    os.kill(self.pid, signal.SIGKILL)
                    return False
                try:
                    view = view[os.write(self._outbox, view[:READ_BLOCK]):]
                except BlockingIOError:  # less room than select promised: wait again
                    continue
        return True

    def result(self) -> Any:
        """The job's value, from the worker if it delivers within the timeout, else rerun here."""
        if self._outbox >= 0:
            os.close(self._outbox)
            self._outbox = -1
        sent = self._collect()
        self._reap()
        if sent is None:
            return self.fn(*self.args, *self._local_receive())
        self.ran_in_worker = True
        meta, buffers = sent
        return pickle.loads(meta, buffers=buffers)

    def cancel(self) -> None:
        """Kill the worker and forget the job (the caller gave up on it: an error upstream)."""
        for fd in (self._fd, self._outbox):
            if fd >= 0:
                os.close(fd)
        self._fd = self._outbox = -1
        if not self._reaped:
            os.kill(self.pid, signal.SIGKILL)  # a zombie until reaped: never gone before
            self._reap()

    def _local_receive(self) -> tuple[Callable[[], Any], ...]:
        """The ``receive`` argument of a fed job rerun here: the values sent, in order (nothing
        unfed)."""
        if not self._fed:
            return ()
        values = iter(list(self._sent))

        def receive() -> Any:
            try:
                return next(values)
            except StopIteration:
                raise RuntimeError("a fed job asked for a value that was never sent") from None

        return (receive,)

    def _collect(self) -> tuple[bytearray, list[bytearray]] | None:
        """The result as sent (``_send``: the pickle and its out-of-band buffers), or None when
        the worker stalled or died without one."""
        self._last = self._started
        try:
            return _read_message(self._read_into)
        finally:
            os.close(self._fd)
            self._fd = -1

    def _read_into(self, target: bytearray) -> bool:
        """Fill ``target`` from the worker's pipe; False when it stalls past the timeout (it is
        killed) or closes the pipe first (it died)."""
        view, pos = memoryview(target), 0
        while pos < len(target):
            wait = self.timeout_s - (time.monotonic() - self._last)
            if wait <= 0 or not select.select([self._fd], [], [], wait)[0]:
                os.kill(self.pid, signal.SIGKILL)
                return False
            got = os.readv(self._fd, [view[pos:pos + READ_BLOCK]])
            if not got:
                return False
            pos += got
            self._last = time.monotonic()
        return True

    def _reap(self) -> None:
        os.waitpid(self.pid, 0)
        self._reaped = True


def _worker(parent: int, fd: int, fn: Callable[..., Any], args: tuple) -> None:
    """The forked child: compute, send the result (``_send``), exit without running the
    parent's cleanup (atexit handlers, buffered files belong to the parent)."""
    code = 1
    try:
        die_with_parent(parent)
        _send(fd, fn(*args))
        code = 0
    except BaseException:  # the caller reruns the job and meets the error itself
        code = 1
    finally:
        os._exit(code)


def _message(value: Any) -> list[Any]:
    """``value`` as the parts written to a pipe: a head (``b"ok"``, the pickle's length, the
    number of buffers) with the buffers' lengths, the pickle, then the buffers. Pickle protocol 5
    hands the arrays' memory over out of band, so neither side ever holds a second copy of them
    (a 6 h recording's columns are 160 MB)."""
    buffers: list[pickle.PickleBuffer] = []
    meta = pickle.dumps(value, protocol=5, buffer_callback=buffers.append)
    raws = [b.raw() for b in buffers]
    head = _HEAD.pack(b"ok", len(meta), len(raws)) + struct.pack(
        f"<{len(raws)}Q", *(r.nbytes for r in raws))
    return [head, meta, *raws]


def _send(fd: int, value: Any) -> None:
    """Write ``value`` to the pipe (``_message``), blocking until the reader has taken it."""
    for part in _message(value):
        view = memoryview(part).cast("B")
        while view:
            view = view[os.write(fd, view):]


def _read_message(read_into: Callable[[bytearray], bool]
                  ) -> tuple[bytearray, list[bytearray]] | None:
    """One value as ``_send`` wrote it (the pickle and its out-of-band buffers), read by
    ``read_into`` (which fills a buffer, or returns False: a stall or a closed pipe, None)."""
    head = bytearray(_HEAD.size)
    if not read_into(head):
        return None
    tag, meta_size, count = _HEAD.unpack(head)
    if tag != b"ok":
        return None
    sizes = bytearray(8 * count)
    if not read_into(sizes):
        return None
    meta = bytearray(meta_size)
    buffers = [bytearray(n) for n in struct.unpack(f"<{count}Q", sizes)]
    if not all(read_into(b) for b in (meta, *buffers)):
        return None
    return meta, buffers


def _read_value(fd: int) -> Any:
    """In a fed worker: wait for the next value its parent sends (``Beside.send``); the parent
    gone, the worker ends (it has nothing to work on)."""

    def read_into(target: bytearray) -> bool:
        view, pos = memoryview(target), 0
        while pos < len(target):
            got = os.readv(fd, [view[pos:pos + READ_BLOCK]])
            if not got:
                return False
            pos += got
        return True

    sent = _read_message(read_into)
    if sent is None:
        os._exit(1)
    meta, buffers = sent
    return pickle.loads(meta, buffers=buffers)


def beside_fed(fn: Callable[..., Any], *args: Any, timeout_s: float) -> Beside | None:
    """Start ``fn(*args, receive)`` in a forked worker, as ``beside`` does: each ``receive()``
    waits for the next value the caller gives ``send`` later (the job starts on what is known
    now and takes the rest as it comes). None where forking is unsafe or pointless: the caller
    then runs ``fn`` itself once it has the values, with a ``receive`` that returns them. Send
    only the values ``fn`` reads: one it never takes waits in the pipe, and a large one (past
    the pipe's 64 kB) waits ``timeout_s`` and then has the job rerun here."""
    if not _can_fork(1):
        return None
    return Beside(fn, args, timeout_s, fed=True)


class Here:
    """A job no worker could be forked for (``ahead``): ``result`` runs it in this process."""

    ran_in_worker = False

    def __init__(self, fn: Callable[..., Any], args: tuple) -> None:
        self.fn, self.args = fn, args

    def result(self) -> Any:
        return self.fn(*self.args)

    def cancel(self) -> None:
        """Nothing has run yet: nothing to stop."""


def ahead(fn: Callable[..., Any], *args: Any, timeout_s: float) -> Beside | Here:
    """``beside``, or where no worker can be forked the job to run here: either way
    ``result()`` gives ``fn(*args)`` and ``cancel()`` drops the job (the caller gave up)."""
    job = beside(fn, *args, timeout_s=timeout_s)
    return Here(fn, args) if job is None else job


def beside(fn: Callable[..., Any], *args: Any, timeout_s: float) -> Beside | None:
    """Start ``fn(*args)`` in a forked worker that dies with this process; None where forking is
    unsafe or pointless (the caller then runs ``fn`` itself). ``timeout_s``: the longest the
    worker may go without delivering, from its start or its last block sent, before it is killed
    and the job rerun in-process (s)."""
    if not _can_fork(1):
        return None
    return Beside(fn, args, timeout_s)
