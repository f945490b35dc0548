"""The decode started before the analysis stack is imported.

A replay process spends its first second importing pandas, scipy and the detectors, on one
core, while the other has nothing to do; decoding needs none of them. So the ``replay`` command
forks the decode first (``decode_ahead``: a worker that dies with the process, see
``parallel.beside``), imports the rest meanwhile, and then takes the decoded recording. The
recording travels back pickled through a pipe, so this is done only for inputs up to
``worker.decode_ahead_max_mb``; a larger one, or a machine with one core, is decoded in the
replay itself. A decode that fails in the worker is done again in the caller, where it raises
its own error (the same one-line message and exit code).

A finished MCAP is decoded in two halves, each in a worker (``telemetry.mcap_halves``: the data
section cut at its middle chunk), so both cores decode while this process imports, and joined
where the second half's walk is the sequential walk's own from the cut. Where the first half
shows it is not (damage, odd records), its worker decodes the whole file at once, still ahead;
where only the join shows it, the file is decoded whole here. Every damage report so comes from
the one sequential walk.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path

from ..errors import InputUnreadableError, UsageError
from ..parallel import beside
from ..telemetry.mcap_halves import McapHalf, decode_half, join_halves, middle_chunk
from ..telemetry.recording import Recording
from ..telemetry.sequence import check_sequence
from ..telemetry.stream import open_stream, reading_limits
from .estimator_settings import WorkerSettings


def decode_ahead(path: Path, max_chunk_mb: float | None,
                 settings: WorkerSettings = WorkerSettings()) -> Callable[[], Recording] | None:
    """Start decoding ``path`` in a worker; returns the function that waits for the Recording,
    or None where the input is not a file, is over ``settings.decode_ahead_max_mb`` or no worker
    can be forked (the caller then decodes it itself)."""
    try:
        size = path.stat().st_size if path.is_file() else None
    except OSError:
        size = None
    if size is None or size > settings.decode_ahead_max_mb * (1 << 20):
        return None
    decode = partial(open_stream, path, max_chunk_mb=max_chunk_mb)
    timeout_s = settings.floor_s + settings.per_byte_s * size
    halves = _in_halves(path, max_chunk_mb, timeout_s)
    if halves is not None:
        return halves
    job = beside(decode, timeout_s=timeout_s)
    return None if job is None else job.result


def _in_halves(path: Path, max_chunk_mb: float | None,
               timeout_s: float) -> Callable[[], Recording] | None:
    """Start decoding a finished MCAP in two halves, each in a worker; the function that joins
    them (or decodes the file whole where they cannot be joined), or None where the file
    cannot be cut or no worker can be forked."""
    try:
        max_bytes = reading_limits(max_chunk_mb, None).max_chunk_bytes
        cut = middle_chunk(path)
    except (UsageError, OSError):
        return None  # the caller's own decode raises the error
    if cut is None:
        return None
    at, end = cut
    # the first worker may decode the whole file after its half: twice the time to answer
    first = beside(partial(_first_half, path, max_bytes, at, max_chunk_mb),
                   timeout_s=2.0 * timeout_s)
    if first is None:
        return None
    second = beside(partial(_half, path, max_bytes, at, None), timeout_s=timeout_s)
    if second is None:
        first.cancel()
        return None

    def joined() -> Recording:
        a = first.result()
        if isinstance(a, Recording):  # decoded whole, ahead: the second half is not needed
            second.cancel()
            return a
        b = second.result()
        try:
            rec = None if a is None or b is None else join_halves(path, max_bytes, a, b, at,
                                                                   end)
        except OSError:
            rec = None  # the whole decode reports it, in one line
        if rec is None:
            return open_stream(path, max_chunk_mb=max_chunk_mb)
        rec.placement = check_sequence(rec.columns, rec.report)
        return rec

    return joined


def _first_half(path: Path, max_bytes: int, cut: int,
                max_chunk_mb: float | None) -> McapHalf | Recording | None:
    """The first half's walk; where it is not ordinary (``McapHalf.ordinary``: damage, odd
    records) the halves cannot be joined, so this worker decodes the whole file at once, still
    ahead of the imports (None where that fails: the caller's decode reports it)."""
    half = _half(path, max_bytes, 0, cut)
    if half is not None and half.ordinary(cut):
        return half
    try:
        return open_stream(path, max_chunk_mb=max_chunk_mb)
    except InputUnreadableError:  # the caller's own decode raises it again, as the command does
        return None


def _half(path: Path, max_bytes: int, start: int, stop: int | None) -> McapHalf | None:
    """One half's walk, or None where the file could not be read (it is then decoded whole,
    which reports that in one line). The walk itself counts damage instead of raising."""
    try:
        return decode_half(path, max_bytes, start, stop)
    except OSError:
        return None
