"""Frames <-> CAN messages, driven by ``telemetry_schemas/sdanc.dbc`` (DESIGN.md principle 2).

One encoder and one decoder per frame kind, both built from the DBC at run time:

* encoding goes through cantools (``Message.encode``, strict range checks);
* decoding uses, per CAN identifier, a small function generated from the DBC's signal layout
  (start bit, length, signedness, scale, offset: the same ``raw * scale + offset`` cantools
  computes), because decoding long recordings is the hot path. Tests check it against
  ``cantools`` on every message.

A frame kind may travel in several messages (``FramePart`` / ``FrameParts`` attributes);
``can_assembler.CanFrameAssembler`` pairs them and reports every message it could not use.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import cantools

import telemetry_schemas as ts

from . import contract
from .contract import WireRangeError
from .frames import FRAME_BY_KIND, Frame

VERSION_KIND = "schema_version"


class EncodeError(WireRangeError):
    """A frame whose values do not fit the wire contract (the CAN writer refuses it)."""


@dataclass(frozen=True)
class SignalSpec:
    """One DBC signal as the codec uses it."""

    name: str
    field: str
    role: str  # "value", "part" or "key"
    start: int
    length: int
    signed: bool
    scale: float | int
    offset: float | int
    minimum: float | int | None
    maximum: float | int | None

    def bounds(self) -> tuple[float | int, float | int] | None:
        """(lo, hi) physical bounds a decoded value must be checked against, or None when every
        raw value of the signal's width is inside its DBC range.

        The bounds are the range's end points put through the decoder's own arithmetic
        (raw * scale + offset, monotonic for scale > 0), so that the check is exact.
        """
        if self.minimum is None or self.maximum is None:
            return None
        lo_raw = round((self.minimum - self.offset) / self.scale)
        hi_raw = round((self.maximum - self.offset) / self.scale)
        full_lo = -(1 << (self.length - 1)) if self.signed else 0
        full_hi = (1 << (self.length - 1)) - 1 if self.signed else (1 << self.length) - 1
        if lo_raw <= full_lo and full_hi <= hi_raw:
            return None
        if self.scale == 1 and self.offset == 0:
            return lo_raw, hi_raw
        return lo_raw * self.scale + self.offset, hi_raw * self.scale + self.offset


@dataclass(frozen=True)
class MessageSpec:
    """One DBC message: identifier, length, frame kind, part number and signals."""

    frame_id: int
    name: str
    length: int
    kind: str
    part: int
    parts: int
    signals: tuple[SignalSpec, ...]
    cantools_message: Any = dataclasses.field(compare=False, repr=False)

    @property
    def checks(self) -> tuple[tuple[int, float | int, float | int], ...]:
        """(signal index, lo, hi) of every signal whose decoded value needs a range check."""
        out = []
        for i, sig in enumerate(self.signals):
            bounds = sig.bounds()
            if bounds is not None:
                out.append((i, *bounds))
        return tuple(out)

    def violation(self, values: tuple) -> tuple[SignalSpec, int | float] | None:
        """The first signal of decoded ``values`` outside its DBC range, with its value."""
        for i, lo, hi in self.checks:
            if not lo <= values[i] <= hi:
                return self.signals[i], values[i]
        return None


def field_types(cls: type) -> dict[str, str]:
    return {f.name: str(f.type) for f in dataclasses.fields(cls)}


def _signal_expr(sig: SignalSpec) -> str:
    mask = (1 << sig.length) - 1
    expr = f"((r >> {sig.start}) & {mask})" if sig.start else f"(r & {mask})"
    if sig.signed:
        half = 1 << (sig.length - 1)
        expr = f"(({expr} ^ {half}) - {half})"
    if not (sig.scale == 1 and sig.offset == 0):
        expr = f"({expr} * {sig.scale!r} + {sig.offset!r})"
    return expr


class CanCodec:
    """Encoder and decoder of every frame kind, derived from one cantools database."""

    def __init__(self, db=None) -> None:
        self.db = db if db is not None else ts.load_dbc()
        self.schema_version = str(self.db.dbc.attributes["SchemaVersion"].value)
        self.by_id: dict[int, MessageSpec] = {}
        self.by_kind: dict[str, list[MessageSpec]] = {}
        for message in self.db.messages:
            if message.is_extended_frame or message.is_fd or message.length > 8:
                raise ValueError(f"{message.name}: the contract is classic CAN, 11-bit ids")
            part, parts = ts.message_part(message)
            signals = []
            for s in message.signals:
                if s.byte_order != "little_endian" or s.is_float or s.scale <= 0:
                    raise ValueError(f"{message.name}.{s.name}: only little-endian integers "
                                     "with a positive scale")
                field, role = ts.signal_field(s.name)
                signals.append(SignalSpec(
                    s.name, field, role, s.start, s.length, s.is_signed,
                    s.scale, s.offset, s.minimum, s.maximum,
                ))
            spec = MessageSpec(
                message.frame_id, message.name, message.length, ts.message_kind(message),
                part, parts, tuple(signals), message,
            )
            self.by_id[spec.frame_id] = spec
            self.by_kind.setdefault(spec.kind, []).append(spec)
        for specs in self.by_kind.values():
            specs.sort(key=lambda m: m.part)
        self.version_id = self.by_kind[VERSION_KIND][0].frame_id
        self._check_kinds()
        self._raw_decoders = {fid: self._compile_raw(spec) for fid, spec in self.by_id.items()}
        self._single = {
            spec.frame_id: self._compile_single(spec)
            for spec in self.by_id.values()
            if spec.parts == 1 and spec.kind in FRAME_BY_KIND
        }

    # -- layout checks ---------------------------------------------------------------------

    def _check_kinds(self) -> None:
        for kind, cls in FRAME_BY_KIND.items():
            fields = {f.name for f in dataclasses.fields(cls)}
            specs = self.by_kind.get(kind)
            if not specs:
                raise ValueError(f"the DBC has no message for frame kind {kind!r}")
            carried = {s.field for m in specs for s in m.signals if s.role != "key"}
            if carried != fields:
                raise ValueError(f"{kind}: DBC signals carry {sorted(carried)}, "
                                 f"frame has {sorted(fields)}")

    # -- encoding --------------------------------------------------------------------------

    def encode_version(self) -> tuple[int, bytes]:
        """The schema-version message that starts every CAN log."""
        major, minor, patch = (int(x) for x in self.schema_version.split("."))
        spec = self.by_kind[VERSION_KIND][0]
        data = spec.cantools_message.encode(
            {"schema_major": major, "schema_minor": minor, "schema_patch": patch}
        )
        return spec.frame_id, bytes(data)

    def signal_values(self, frame: Frame, spec: MessageSpec) -> dict[str, int | float]:
        """Physical signal values of one message of ``frame`` (parts split, keys derived)."""
        values: dict[str, int | float] = {}
        parts: dict[str, list[SignalSpec]] = {}
        for sig in spec.signals:
            raw = getattr(frame, sig.field)
            if isinstance(raw, bool):
                raw = int(raw)
            if sig.role == "value":
                values[sig.name] = raw
            elif sig.role == "key":
                values[sig.name] = int(raw) % (1 << sig.length)
            else:
                parts.setdefault(sig.field, []).append(sig)
        for field in parts:
            # parts of a field are spread over the field's messages: split by descending scale
            all_parts = sorted(
                (s for m in self.by_kind[spec.kind] for s in m.signals
                 if s.field == field and s.role == "part"),
                key=lambda s: -s.scale,
            )
            remaining = int(getattr(frame, field))
            for i, sig in enumerate(all_parts):
                last = i == len(all_parts) - 1
                share = remaining if last else (remaining // sig.scale) * sig.scale
                remaining -= share
                if sig in spec.signals:
                    values[sig.name] = share
        return values

    def encode(self, frame: Frame) -> list[tuple[int, bytes]]:
        """The CAN messages (identifier, data) that carry ``frame``, in sending order."""
        bad = contract.violation(frame)
        if bad is not None:
            raise EncodeError(contract.describe(frame.KIND, *bad))
        out = []
        for spec in self.by_kind[frame.KIND]:
            values = self.signal_values(frame, spec)
            try:
                data = spec.cantools_message.encode(values, scaling=True, strict=True)
            except cantools.database.EncodeError as exc:  # a signal range the schema allows
                raise EncodeError(f"{frame.KIND} does not fit {spec.name}: {exc}") from None
            out.append((spec.frame_id, bytes(data)))
        return out

    # -- decoding --------------------------------------------------------------------------

    def _compile_raw(self, spec: MessageSpec) -> Callable[[bytes], tuple]:
        exprs = ", ".join(_signal_expr(s) for s in spec.signals)
        src = f"def _dec(data):\n    r = _from(data, 'little')\n    return ({exprs},)\n"
        env: dict[str, Any] = {"_from": int.from_bytes}
        exec(compile(src, f"<dbc {spec.name}>", "exec"), env)  # noqa: S102 - generated from DBC
        return env["_dec"]

    def _compile_single(self, spec: MessageSpec) -> Callable[[bytes], Frame | None]:
        """Decoder straight to the frame for a one-message kind (parts summed, as ``assemble``);
        None when a signal is outside its DBC range (the caller reports it)."""
        cls = FRAME_BY_KIND[spec.kind]
        types = field_types(cls)
        by_field: dict[str, list[SignalSpec]] = {}
        for sig in spec.signals:
            by_field.setdefault(sig.field, []).append(sig)
        args = []
        for f in dataclasses.fields(cls):
            sigs = by_field[f.name]
            expr = " + ".join(_signal_expr(sig) for sig in sigs)
            if types[f.name] == "bool":
                expr = f"({expr}) != 0"
            elif types[f.name] == "float":
                expr = f"float({expr})"
            args.append(expr)
        guards = "".join(
            f"    if not {lo!r} <= {_signal_expr(spec.signals[i])} <= {hi!r}:\n"
            "        return None\n"
            for i, lo, hi in spec.checks)
        src = (f"def _dec(data):\n    r = _from(data, 'little')\n{guards}"
               f"    return _cls({', '.join(args)})\n")
        env: dict[str, Any] = {"_from": int.from_bytes, "_cls": cls}
        exec(compile(src, f"<dbc {spec.name} frame>", "exec"), env)  # noqa: S102
        return env["_dec"]

    def decode_signals(self, frame_id: int, data: bytes) -> dict[str, int | float]:
        """Physical values of every signal of one message (same result as cantools)."""
        spec = self.by_id[frame_id]
        return dict(zip((s.name for s in spec.signals), self._raw_decoders[frame_id](data),
                        strict=True))

    def assemble(self, kind: str, signals: dict[str, int | float]) -> Frame:
        """A frame from the physical values of all its messages' signals (parts summed)."""
        cls = FRAME_BY_KIND[kind]
        types = field_types(cls)
        values: dict[str, Any] = {}
        for spec in self.by_kind[kind]:
            for sig in spec.signals:
                if sig.role == "value":
                    values[sig.field] = signals[sig.name]
                elif sig.role == "part":
                    values[sig.field] = values.get(sig.field, 0) + signals[sig.name]
        for name, typ in types.items():
            if typ == "bool":
                values[name] = bool(values[name])
            elif typ == "float":
                values[name] = float(values[name])
            else:
                values[name] = int(values[name])
        return cls(**values)


@lru_cache(maxsize=1)
def default_codec() -> CanCodec:
    """The codec of the shipped DBC, built once per process."""
    return CanCodec()


@dataclass(frozen=True)
class GridSpec:
    """Compatibility view of a ``contract`` grid rule for ``ground/replay.housekeeping_grid``.

    Delete with ``grid_specs`` and ``fast_on_grid`` once ground/ and simulate.py call
    ``contract.grid`` / ``contract.on_grid`` directly.
    """

    field: str
    scale: float | int
    offset: float | int
    lo: float | None
    hi: float | None


def grid_specs(codec: CanCodec, kind: str) -> tuple[GridSpec, ...]:
    """The grid of every scaled field of ``kind`` (compatibility: use ``contract.grid``)."""
    del codec  # the contract reads the shipped DBC
    return tuple(GridSpec(r.field, r.scale, r.offset, r.minimum, r.maximum)
                 for r in contract.wire().kind_rules(kind) if r.scaled)


def fast_on_grid(kind: str) -> Callable[[Frame], Frame]:
    """``contract.on_grid`` for frames of ``kind`` (compatibility for simulate.py)."""
    return contract.on_grid_for(kind)
