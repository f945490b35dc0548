"""CAN messages decoded a batch at a time, straight into columns (the fast path of long logs).

``BatchDecoder.decode`` takes the messages of one piece of a log (a BLF container) as arrays:
identifiers, data lengths, payloads as little-endian 64-bit words, receive times. When every
message is one the ``CanFrameAssembler`` would take on its fast path (a known identifier with
its DBC length, every signal in its DBC range, the parts of each multi-message frame complete,
in order and paired by their keys, no frame pending from before), the frames are built with
numpy, signal by signal, by the same arithmetic as the assembler's compiled decoders (raw bits
shifted and masked, sign-extended, times scale plus offset, parts summed), so the columns are
the ones the assembler would give, frame for frame (tests check it on every fixture). Anything
else returns None, and the caller feeds that piece message by message: damage is always
judged, and reported, by the assembler. Hand-written (not cantools' per-message decode) because
this is the hot loop of a BLF replay: a day-long pass has millions of messages.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .can_assembler import CanFrameAssembler
from .can_codec import MessageSpec, SignalSpec
from .columns import DTYPES, FIELDS, KIND_CODE, FrameColumns, empty_fields
from .frames import FRAME_BY_KIND

ID_SPACE = 1 << 11
"""Classic CAN identifiers (11 bits): the lookup tables' size."""
_NONE, _SINGLE, _MULTI = 0, 1, 2


@dataclass(frozen=True)
class _Kind:
    """A frame kind's messages: their specs by part (one for a single-message kind)."""

    kind: str
    specs: tuple[MessageSpec, ...]


def _signal(u: np.ndarray, sig: SignalSpec) -> np.ndarray:
    """Physical values of ``sig`` in payloads ``u`` (uint64), as the compiled decoder gives."""
    raw = ((u >> np.uint64(sig.start)) & np.uint64((1 << sig.length) - 1)).astype(np.int64)
    if sig.signed:
        half = 1 << (sig.length - 1)
        raw = (raw ^ half) - half
    if sig.scale == 1 and sig.offset == 0:
        return raw
    return raw * sig.scale + sig.offset


class BatchDecoder:
    """Decodes batches of messages into columns for ``asm`` (see the module notes)."""

    def __init__(self, asm: CanFrameAssembler) -> None:
        self.asm = asm
        self.decoded = 0  # frames this decoder built (the rest went message by message)
        codec = asm.codec
        self.role = np.zeros(ID_SPACE, dtype=np.int8)
        self.length = np.full(ID_SPACE, -1, dtype=np.int64)
        self.kinds: dict[str, _Kind] = {}
        for spec in codec.by_id.values():
            if spec.kind not in FIELDS or spec.frame_id >= ID_SPACE:
                continue  # the schema-version message, or no frame kind: the slow path
            self.role[spec.frame_id] = _SINGLE if spec.parts == 1 else _MULTI
            self.length[spec.frame_id] = spec.length
        for kind, specs in codec.by_kind.items():
            if kind in FIELDS:
                self.kinds[kind] = _Kind(kind, tuple(sorted(specs, key=lambda s: s.part)))

    def knows(self, frame_id: int) -> bool:
        """The identifier is one of a frame kind's messages (not the schema version)."""
        return 0 <= frame_id < ID_SPACE and self.role[frame_id] != _NONE

    def complete_prefix(self, ids: np.ndarray) -> int:
        """The messages of ``ids`` (no frame pending before them) up to the first message of
        the earliest multi-message frame they leave incomplete, assuming each kind's parts
        come in order (``decode`` checks that)."""
        cut = len(ids)
        for k in self.kinds.values():
            if len(k.specs) > 1:
                mine = np.flatnonzero(np.isin(ids, [s.frame_id for s in k.specs]))
                left = len(mine) % len(k.specs)
                if left:
                    cut = min(cut, int(mine[len(mine) - left]))
        return cut

    def decode(self, ids: np.ndarray, dlc: np.ndarray, payload: np.ndarray,
               times_ns: np.ndarray) -> FrameColumns | None:
        """The frames of the messages ``ids`` (int), ``dlc`` (int), ``payload`` (uint64, the
        data bytes little-endian), ``times_ns`` (int64), or None when any of them needs the
        assembler's judgement."""
        if self.asm.pending() or not len(ids):
            return None
        ids = ids.astype(np.int64)
        if np.any(ids >= ID_SPACE) or np.any(self.role[ids] == _NONE) \
                or np.any(self.length[ids] != dlc):
            return None
        done_at: list[np.ndarray] = []  # per kind: stream position of each frame's last part
        first_at: list[np.ndarray] = []
        fields: dict[str, dict[str, np.ndarray]] = {}
        for kind, k in self.kinds.items():
            built = self._kind(k, ids, payload)
            if built is None:
                return None
            cols, first, last = built
            fields[kind] = cols
            first_at.append(first)
            done_at.append(last)
        done = np.concatenate(done_at)
        order = np.argsort(done, kind="stable")
        codes = np.concatenate([np.full(len(d), KIND_CODE[kind], np.int8)
                                for kind, d in zip(self.kinds, done_at, strict=True)])
        times = times_ns[np.concatenate(first_at)[order]].astype(np.uint64)
        for kind in FIELDS:
            fields.setdefault(kind, empty_fields(kind))
        self.decoded += len(codes)
        return FrameColumns(codes[order], fields, times)

    def _kind(self, k: _Kind, ids: np.ndarray, payload: np.ndarray
              ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray] | None:
        """The frames of one kind: columns, position of each frame's first and last message;
        None when its messages break the fast path's rules."""
        parts = len(k.specs)
        at = [np.flatnonzero(ids == spec.frame_id) for spec in k.specs]
        count = len(at[0])
        if any(len(a) != count for a in at):
            return None
        if parts > 1 and count:
            # the parts of each frame in order (the assembler pairs them per kind as they come)
            if not all(np.all(at[j - 1] < at[j]) for j in range(1, parts)) \
                    or not np.all(at[parts - 1][:-1] < at[0][1:]):
                return None
        values: list[list[np.ndarray]] = []
        for spec, pos in zip(k.specs, at, strict=True):
            u = payload[pos]
            vals = [_signal(u, sig) for sig in spec.signals]
            for i, lo, hi in spec.checks:
                if np.any((vals[i] < lo) | (vals[i] > hi)):
                    return None
            values.append(vals)
        first = {sig.name: i for i, sig in enumerate(k.specs[0].signals)}
        for spec, vals in zip(k.specs[1:], values[1:], strict=True):
            for sig, v in zip(spec.signals, vals, strict=True):
                if sig.role == "key" and np.any(values[0][first[sig.field]] % (1 << sig.length)
                                                != v):
                    return None
        sums: dict[str, np.ndarray] = {}
        for spec, vals in zip(k.specs, values, strict=True):
            for sig, v in zip(spec.signals, vals, strict=True):
                if sig.role != "key":
                    sums[sig.field] = v if sig.field not in sums else sums[sig.field] + v
        cols = {}
        for f in dataclasses.fields(FRAME_BY_KIND[k.kind]):
            dtype = DTYPES[k.kind][f.name]
            v = sums[f.name]
            cols[f.name] = (v != 0) if dtype is np.bool_ else v.astype(dtype)
        return cols, at[0], at[parts - 1]

