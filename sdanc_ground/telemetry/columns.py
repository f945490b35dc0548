"""Frames as columns: what the decoders emit instead of one Python object per frame.

``FrameColumns`` holds, for each frame kind, one numpy array per frame field (in the stream order
of that kind's frames), plus two arrays over the whole stream: the kind code of every frame (its
index in ``FRAME_TYPES``, which gives the interleaving of the kinds) and, when the file has them,
the ground receive time of every frame (ns since the Unix epoch). Integers are ``int64`` (every
wire range fits), scaled values ``float64``, booleans ``bool``. A frame of the stream is
``fields[kind][name][rank]`` where rank counts the earlier frames of its kind.

``FrameView`` is the frames of a ``FrameColumns`` as ``Frame`` objects, built block by block while
iterated (never all held), for code that walks frames (sequence checks, ``assemble``).
``columns_from_frames`` goes the other way (CAN logs, tests).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from operator import attrgetter

import numpy as np

from .frames import FRAME_TYPES, Frame

KIND_CODE: dict[str, int] = {cls.KIND: i for i, cls in enumerate(FRAME_TYPES)}
"""Code of each frame kind in ``FrameColumns.kinds`` (its index in ``FRAME_TYPES``)."""
FIELDS: dict[str, tuple[str, ...]] = {
    cls.KIND: tuple(f.name for f in dataclasses.fields(cls)) for cls in FRAME_TYPES}
"""The field names of each kind, in the frame's field order."""
DTYPES: dict[str, dict[str, type]] = {
    cls.KIND: {f.name: {"int": np.int64, "float": np.float64, "bool": np.bool_}[str(f.type)]
               for f in dataclasses.fields(cls)} for cls in FRAME_TYPES}
"""The numpy dtype of each field of each kind."""
Spans = dict[str, tuple[int, int]]
"""Per kind, the (start, stop) of a block's frames in that kind's columns."""
VIEW_BLOCK = 65_536
"""Frames a ``FrameView`` builds at a time: bounds the objects alive while it is walked."""


@dataclass(frozen=True)
class FrameColumns:
    """A decoded frame stream as columns (see the module docstring).

    kinds: int8 kind code of every frame, stream order. fields: kind -> field -> array, for
    every kind in ``FRAME_TYPES`` (empty arrays for a kind absent from the stream).
    log_times_ns: uint64 receive time of every frame (ns since the Unix epoch; MCAP's log_time
        is a u64), or None.
    """

    kinds: np.ndarray
    fields: dict[str, dict[str, np.ndarray]]
    log_times_ns: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.kinds)

    def count(self, kind: str) -> int:
        """Frames of ``kind`` in the stream."""
        return len(next(iter(self.fields[kind].values())))

    def counts(self) -> dict[str, int]:
        """Frames of each kind present in the stream (the DecodeReport's ``frames_by_kind``)."""
        return {kind: n for kind in FIELDS if (n := self.count(kind))}

    def positions(self, kind: str) -> np.ndarray:
        """Stream index of every frame of ``kind`` (its arrival order)."""
        return np.flatnonzero(self.kinds == KIND_CODE[kind])

    def spans(self, size: int = VIEW_BLOCK) -> Iterator[tuple[np.ndarray, Spans]]:
        """The stream ``size`` frames at a time: the block's kind codes and, per kind, the
        (start, stop) of its frames in that kind's columns."""
        start = dict.fromkeys(FIELDS, 0)
        for lo in range(0, len(self.kinds), size):
            block = self.kinds[lo:lo + size]
            counts = np.bincount(block, minlength=len(FRAME_TYPES))
            spans = {}
            for cls in FRAME_TYPES:
                a = start[cls.KIND]
                start[cls.KIND] = a + int(counts[KIND_CODE[cls.KIND]])
                spans[cls.KIND] = (a, start[cls.KIND])
            yield block, spans

    def view(self) -> FrameView:
        """The frames as objects, built block by block while iterated."""
        return FrameView(self)

    def frames(self) -> list[Frame]:
        """Every frame as an object, stream order (compatibility; holds them all)."""
        return list(self.view())


class FrameView:
    """The frames of a ``FrameColumns``, stream order, re-iterable; built ``VIEW_BLOCK`` at a
    time while iterated so that walking them never holds them all."""

    def __init__(self, columns: FrameColumns) -> None:
        self.columns = columns

    def __len__(self) -> int:
        return len(self.columns)

    def __iter__(self) -> Iterator[Frame]:
        for block in self.blocks():
            yield from block

    def blocks(self, size: int = VIEW_BLOCK) -> Iterator[list[Frame]]:
        """The frames, ``size`` at a time (stream order), each block a new list."""
        cols = self.columns
        for block, spans in cols.spans(size):
            nexts = []
            for cls in FRAME_TYPES:
                a, b = spans[cls.KIND]
                if a == b:
                    nexts.append(None)
                    continue
                values = [cols.fields[cls.KIND][name][a:b].tolist() for name in FIELDS[cls.KIND]]
                nexts.append(map(cls, *values).__next__)
            yield [nexts[k]() for k in block.tolist()]


def columns_from_frames(frames: Iterable[Frame],
                        log_times_ns: Sequence[int | None] | None = None) -> FrameColumns:
    """The columns of frame objects (stream order kept); log_times_ns parallel, or None.

    A log time of None (a CAN log line without a time) makes the whole column None.
    """
    frames = list(frames)
    code = {cls: KIND_CODE[cls.KIND] for cls in FRAME_TYPES}
    kinds = np.fromiter(map(code.__getitem__, map(type, frames)), np.int8, len(frames))
    fields: dict[str, dict[str, np.ndarray]] = {}
    for cls in FRAME_TYPES:
        kind = cls.KIND
        items = list(map(frames.__getitem__, np.flatnonzero(kinds == code[cls]).tolist()))
        fields[kind] = {name: np.fromiter(map(attrgetter(name), items), DTYPES[kind][name],
                                          len(items))
                        for name in FIELDS[kind]}
    times = None
    if log_times_ns is not None and None not in log_times_ns:
        times = np.asarray(log_times_ns, dtype=np.uint64)
    return FrameColumns(kinds, fields, times)


def empty_fields(kind: str) -> dict[str, np.ndarray]:
    """Zero-length columns of every field of ``kind``."""
    return {name: np.empty(0, DTYPES[kind][name]) for name in FIELDS[kind]}


class ColumnsBuilder:
    """Collects columns piece by piece (one MCAP chunk at a time) and joins them once.

    ``add(kinds, log_times, fields)``: the frames of one piece, in stream order: their kind codes
    (int8), receive times (uint64, or None when the piece has none: then the whole stream has
    none) and, for each kind present, its field columns. ``add_columns``: a piece as columns.
    """

    def __init__(self) -> None:
        self._kinds: list[np.ndarray] = []
        self._times: list[np.ndarray] = []
        self._fields: dict[str, dict[str, list[np.ndarray]]] = {
            kind: {name: [] for name in names} for kind, names in FIELDS.items()}
        self.n = 0
        self._timed = True

    def add(self, kinds: np.ndarray, log_times: np.ndarray | None,
            fields: dict[str, dict[str, np.ndarray]]) -> None:
        self._kinds.append(kinds)
        if log_times is None:
            self._timed = False
        else:
            self._times.append(log_times)
        for kind, cols in fields.items():
            for name, col in cols.items():
                self._fields[kind][name].append(col)
        self.n += len(kinds)

    def add_columns(self, piece: FrameColumns) -> None:
        self.add(piece.kinds, piece.log_times_ns, piece.fields)

    def build(self) -> FrameColumns:
        """The columns of everything added (the pieces are released)."""
        kinds = np.concatenate(self._kinds) if self._kinds else np.empty(0, np.int8)
        times = np.concatenate(self._times) if self._times else np.empty(0, np.uint64)
        fields = {}
        for kind, cols in self._fields.items():
            fields[kind] = {name: np.concatenate(parts) if parts else
                            np.empty(0, DTYPES[kind][name]) for name, parts in cols.items()}
        self._kinds, self._times, self._fields = [], [], {}
        return FrameColumns(kinds.astype(np.int8, copy=False), fields,
                            times.astype(np.uint64, copy=False) if self._timed else None)
