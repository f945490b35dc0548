"""The decode started before the analysis stack is imported.

A replay process spends its first second importing pandas, scipy and the detectors, on one
core, while the other has nothing to do; decoding needs none of them. So the ``replay`` command
forks the decode first (``decode_ahead``: a worker that dies with the process, see
``parallel.beside``), imports the rest meanwhile, and then takes the decoded recording. The
recording travels back pickled through a pipe, so this is done only for inputs up to
``worker.decode_ahead_max_mb``; a larger one, or a machine with one core, is decoded in the
replay itself. A decode that fails in the worker is done again in the caller, where it raises
its own error (the same one-line message and exit code).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path

from ..parallel import beside
from ..telemetry.recording import Recording
from ..telemetry.stream import open_stream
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
    job = beside(decode, timeout_s=settings.floor_s + settings.per_byte_s * size)
    return None if job is None else job.result
