"""``Recording``: what every decoder returns, whatever the file format."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .columns import FrameColumns, FrameView, columns_from_frames
from .frames import Frame
from .report import DecodeReport
from .timeline import Placement

CLOCK_KINDS = ("acc_sample", "housekeeping")
"""The frame kinds sent once per control cycle with its ``sclk_ms``: they map the spacecraft
clock to receive time (``Recording.clock_pairs``)."""


class Recording:
    """A decoded recording.

    columns: the intact frames as columns, in stream order (the order they appear in the file;
        see ``columns.FrameColumns``). This is what the decoders produce and what long recordings
        should be read through.
    frames: the same frames as ``Frame`` objects (a compatibility list, built on first use and
        kept; ``view()`` walks them without holding them all).
    report: what could not be kept and every irregularity seen (DESIGN.md principle 4).
    metadata: string key/values carried by the file (MCAP metadata; CAN logs carry few).
    log_times_ns: ground receive time of each frame, ns since the Unix epoch, parallel to
        ``frames`` (advisory: several CAN log formats alter it), or None when the file has none.
    format: "blf", "asc", "log", "csv", "trc" or "mcap".
    placement: the pass timeline of the accelerometer samples (``sequence.check_sequence``), set
        by ``open_stream`` so that assembly does not place them again; None until then.

    Build it from columns (``Recording.of_columns``) or, for tests and small tools, from frame
    objects: ``Recording(frames, report, metadata, log_times_ns, format)``.
    """

    def __init__(self, frames: Sequence[Frame], report: DecodeReport,
                 metadata: dict[str, str] | None = None,
                 log_times_ns: Sequence[int | None] | None = None, format: str = "") -> None:
        self.report = report
        self.metadata = dict(metadata or {})
        self.format = format
        self._frames: list[Frame] | None = list(frames)
        self.columns = columns_from_frames(self._frames, log_times_ns)
        self.placement: Placement | None = None
        self._clock: tuple[np.ndarray, np.ndarray] | None = None

    @classmethod
    def of_columns(cls, columns: FrameColumns, report: DecodeReport,
                   metadata: dict[str, str] | None = None, format: str = "") -> Recording:
        """A recording of decoded columns (no frame object is built)."""
        rec = cls.__new__(cls)
        rec.report = report
        rec.metadata = dict(metadata or {})
        rec.format = format
        rec._frames = None
        rec.columns = columns
        rec.placement = None
        rec._clock = None
        return rec

    def release_frames(self) -> None:
        """Drop the frames (columns, objects and placement) once nothing needs them: what the
        file holds can be read again from it. The report, metadata, format and the
        ``clock_pairs`` (16 bytes a cycle) stay."""
        self._clock = self.clock_pairs()
        self.columns = columns_from_frames([])
        self._frames = None
        self.placement = None

    def clock_pairs(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(sclk_ms, log_time_ns), int64, of every intact frame of ``CLOCK_KINDS`` (kind by kind,
        each in stream order): the spacecraft clock against receive time. None when the
        recording has no receive times."""
        if self._clock is not None:
            return self._clock
        times = self.columns.log_times_ns
        if times is None:
            return None
        sclk = [self.columns.fields[kind]["sclk_ms"].astype(np.int64) for kind in CLOCK_KINDS]
        log = [times[self.columns.positions(kind)].astype(np.int64) for kind in CLOCK_KINDS]
        return np.concatenate(sclk), np.concatenate(log)

    @property
    def frames(self) -> list[Frame]:
        """Every frame as an object, stream order (built on first use, then kept)."""
        if self._frames is None:
            self._frames = self.columns.frames()
        return self._frames

    def view(self) -> FrameView | list[Frame]:
        """The frames, stream order, for one or more walks: the kept list when there is one,
        else built block by block while walked (never all held)."""
        return self._frames if self._frames is not None else self.columns.view()

    @property
    def log_times_ns(self) -> list[int] | None:
        """Receive time of each frame, ns since the Unix epoch, or None (a new list)."""
        times = self.columns.log_times_ns
        return None if times is None else times.tolist()

    def __len__(self) -> int:
        return len(self.columns)
