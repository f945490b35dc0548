"""CAN messages -> frames: pairing the messages of multi-message frame kinds and reporting
every message that cannot be used (the stream side of ``can_codec``'s per-message decoders).

A frame kind may travel in several messages (``FramePart`` / ``FrameParts`` attributes of the
DBC); the ``CanFrameAssembler`` pairs them by their ``<field>__key`` signals, judges every
damaged, unknown or orphaned message (counted per kind in the DecodeReport), and hands the kept
frames over as columns.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from .can_codec import VERSION_KIND, CanCodec, MessageSpec, field_types
from .columns import FrameColumns, columns_from_frames
from .frames import FRAME_BY_KIND, Frame
from .report import DecodeReport


class _MultiSpec:
    """How the messages of one multi-message frame kind are paired and merged (from the DBC)."""

    def __init__(self, codec: CanCodec, kind: str) -> None:
        specs = codec.by_kind[kind]
        self.kind = kind
        self.parts = len(specs)
        first = {s.name: i for i, s in enumerate(specs[0].signals)}
        # per part: (position in this part, position in part 0, modulus) of each key signal
        self.keys: list[tuple[tuple[int, int, int], ...]] = []
        for spec in specs:
            keys = []
            for i, sig in enumerate(spec.signals):
                if sig.role == "key":
                    keys.append((i, first[sig.field], 1 << sig.length))
            self.keys.append(tuple(keys))
        cls = FRAME_BY_KIND[kind]
        types = field_types(cls)
        exprs: dict[str, list[str]] = {}
        for j, spec in enumerate(specs):
            for i, sig in enumerate(spec.signals):
                if sig.role != "key":
                    exprs.setdefault(sig.field, []).append(f"p[{j}][{i}]")
        args = []
        for f in dataclasses.fields(cls):
            expr = " + ".join(exprs[f.name])
            if types[f.name] == "bool":
                expr = f"({expr}) != 0"
            elif types[f.name] == "float":
                expr = f"float({expr})"
            args.append(expr)
        src = f"def _build(p):\n    return _cls({', '.join(args)})\n"
        env: dict[str, Any] = {"_cls": cls}
        exec(compile(src, f"<dbc {kind} builder>", "exec"), env)  # noqa: S102
        self.build: Callable[[list[tuple]], Frame] = env["_build"]


class CanFrameAssembler:
    """Turns a stream of CAN messages into frames, reporting every message it cannot use.

    ``feed`` one message at a time: identifier, data, where (an int or str the reader's
    ``locate`` turns into a human readable place; formatted only when there is something to
    report) and the ground receive time in ns. ``feed_invalid`` for records that are no classic
    data frame; ``finish`` at the end. Kept frames are in ``frames`` in stream order (a
    multi-message frame is placed where its last message arrived), with their receive times in
    ``log_times_ns`` (that of their first message).
    """

    def __init__(self, codec: CanCodec, report: DecodeReport,
                 locate: Callable[[Any], str] = str) -> None:
        self.codec = codec
        self.report = report
        self.locate = locate
        self.frames: list[Frame] = []
        self.log_times_ns: list[int | None] = []
        self._fast = {fid: (codec.by_id[fid].length, dec) for fid, dec in codec._single.items()}
        self._raw = codec._raw_decoders
        self._specs = codec.by_id
        self._multi = {kind: _MultiSpec(codec, kind) for kind, specs in codec.by_kind.items()
                       if kind in FRAME_BY_KIND and len(specs) > 1}
        self._pending: dict[str, tuple[list[tuple], Any, int | None]] = {}
        # fast path of multi-message kinds:
        # id -> (length, decoder, part, keys, _MultiSpec, range checks, MessageSpec)
        self._mfast = {
            spec.frame_id: (spec.length, self._raw[spec.frame_id], spec.part,
                            self._multi[spec.kind].keys[spec.part], self._multi[spec.kind],
                            spec.checks, spec)
            for spec in codec.by_id.values() if spec.kind in self._multi
        }
        self._other = 0
        self.version_seen = False
        self.pieces: list[FrameColumns] = []

    def pending(self) -> bool:
        """A multi-message frame is waiting for more of its messages."""
        return bool(self._pending)

    def add_columns(self, piece: FrameColumns) -> None:
        """Frames decoded elsewhere (``can_batch``), after those assembled so far."""
        self._flush()
        self.pieces.append(piece)

    def take_columns(self) -> list[FrameColumns]:
        """Every frame kept since the last call, as columns in stream order (handed over)."""
        self._flush()
        out, self.pieces = self.pieces, []
        return out

    def _flush(self) -> None:
        if self.frames:
            self.pieces.append(columns_from_frames(self.frames, self.log_times_ns))
            self.frames, self.log_times_ns = [], []

    @property
    def messages_seen(self) -> int:
        return len(self.frames) + self._other

    def feed(self, frame_id: int, data: bytes, where: Any, log_time_ns: int | None) -> None:
        fast = self._fast.get(frame_id)
        if fast is not None and len(data) == fast[0]:
            frame = fast[1](data)
            if frame is not None:  # else a value outside the contract: the slow path says which
                self.frames.append(frame)
                self.log_times_ns.append(log_time_ns)
                return
        mfast = self._mfast.get(frame_id)
        if mfast is not None and len(data) == mfast[0] and self._fast_part(mfast, data, where,
                                                                           log_time_ns):
            return
        self._other += 1
        spec = self._specs.get(frame_id)
        if spec is None:
            self.report.add("unknown_id", self.locate(where),
                            f"CAN id 0x{frame_id:03X} is not in the DBC", 1)
            return
        if len(data) != spec.length:
            self.report.add("wrong_length", self.locate(where),
                            f"{spec.name} (0x{frame_id:03X}) has {len(data)} data bytes, "
                            f"the DBC says {spec.length}", 1)
            return
        if spec.kind == VERSION_KIND:
            self._version(data, where)
            return
        values = self._raw[frame_id](data)
        bad = spec.violation(values)
        if bad is not None:
            sig, value = bad
            if spec.kind in self._pending and spec.part > 0:
                self._drop(spec.kind, f"{spec.name} at {self.locate(where)} is out of range")
            self.report.add("out_of_range", self.locate(where),
                            f"{spec.name}.{sig.name} = {value!r} is outside the DBC range "
                            f"{sig.minimum}..{sig.maximum}: message dropped", 1)
            return
        self._part(spec, values, where, log_time_ns)

    def _fast_part(self, mfast: tuple, data: bytes, where: Any, log_time_ns: int | None) -> bool:
        """One message of a multi-message frame, when it continues the frame as expected and its
        values are in range; False leaves it to the slow path (which reports why)."""
        values = mfast[1](data)
        if mfast[5] and mfast[6].violation(values) is not None:
            return False
        part = mfast[2]
        kind = mfast[4].kind
        pending = self._pending.get(kind)
        if part == 0:
            if pending is None:
                self._pending[kind] = ([values], where, log_time_ns)
                return True
            return False
        if pending is None or len(pending[0]) != part:
            return False
        parts = pending[0]
        first = parts[0]
        for pk, p0, mod in mfast[3]:
            if first[p0] % mod != values[pk]:
                return False
        parts.append(values)
        if len(parts) == mfast[4].parts:
            del self._pending[kind]
            self.frames.append(mfast[4].build(parts))
            self.log_times_ns.append(pending[2])
        return True

    def feed_invalid(self, frame_id: int, where: Any, what: str) -> None:
        """A record that is no classic 11-bit data frame (error, remote, 29-bit, FD)."""
        self._other += 1
        self.report.add("garbage", self.locate(where),
                        f"{what} (id 0x{frame_id:X}): not in the contract", 1)

    def _version(self, data: bytes, where: Any) -> None:
        major, minor, patch = self._raw[self.codec.version_id](data)
        version = f"{major}.{minor}.{patch}"
        self.version_seen = True
        if self.report.schema_version is None:
            self.report.schema_version = version
        elif self.report.schema_version != version:
            self.report.add("garbage", self.locate(where),
                            f"second schema version {version} after "
                            f"{self.report.schema_version}")

    def _part(self, spec: MessageSpec, values: tuple, where: Any, t_ns: int | None) -> None:
        kind = spec.kind
        multi = self._multi[kind]
        pending = self._pending.get(kind)
        part = spec.part
        if part == 0:
            if pending is not None:
                self._drop(kind, f"the next {kind} frame started at {self.locate(where)}")
            self._pending[kind] = ([values], where, t_ns)
            return
        ok = pending is not None and len(pending[0]) == part
        if ok:
            first = pending[0][0]
            for pk, p0, mod in multi.keys[part]:
                if first[p0] % mod != values[pk]:
                    ok = False
                    break
        if not ok:
            if pending is not None:
                self._drop(kind, f"{spec.name} at {self.locate(where)} does not continue it")
            self.report.add("incomplete", self.locate(where),
                            f"{spec.name} without the earlier messages of its {kind} frame", 1)
            return
        parts = pending[0]
        parts.append(values)
        if len(parts) == multi.parts:
            del self._pending[kind]
            self.frames.append(multi.build(parts))
            self.log_times_ns.append(pending[2])

    def _drop(self, kind: str, why: str) -> None:
        parts, where, _ = self._pending.pop(kind)
        self.report.add("incomplete", self.locate(where),
                        f"{kind} frame with {len(parts)} of {self._multi[kind].parts} "
                        f"messages: {why}", len(parts))

    def finish(self, *, truncated: bool = False) -> None:
        """Report frames still waiting for messages (the stream ended inside them)."""
        for kind in list(self._pending):
            self._drop(kind, "the recording ends" + (" (truncated)" if truncated else ""))


def decode_frames(codec: CanCodec, messages: list[tuple[int, bytes]]) -> list[Frame]:
    """Decode intact, complete (identifier, data) messages (a test helper; logs go through a
    ``CanFrameAssembler``, which reports what it cannot use)."""
    report = DecodeReport("<memory>", "can")
    asm = CanFrameAssembler(codec, report)
    for i, (fid, data) in enumerate(messages):
        asm.feed(fid, data, f"message {i}", None)
    asm.finish()
    return asm.frames
