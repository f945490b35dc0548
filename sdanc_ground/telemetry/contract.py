"""The wire contract in code: every width, wrap, range and grid, derived from the contract files.

``telemetry_schemas/sdanc.dbc`` gives each field's bit width, scale and offset (and, in its
signal comments, which counters wrap); the JSON Schemas give each field's JSON type and range.
Nothing here restates a width: ``wire()`` reads them once per process. Use

* ``wire().seq_modulus`` / ``acc_counter_bits`` / ``sclk_wrap_ms`` / ``mode_bits`` for the
  widths the ground and the simulator need;
* ``grid(kind, field, values)`` (numpy, vectorised) and ``on_grid(frame)`` (one frame): the value
  as the wire carries it (scaled floats rounded to the DBC grid and saturated to the range,
  wrapping counters taken modulo their width; other integers unchanged). One set of rules serves
  both, and both equal a cantools encode / decode round trip (tests check it);
* ``violation(frame)`` / ``check_frame(frame)``: readers turn a value outside the contract into
  damage, writers refuse it with ``WireRangeError``;
* ``receive_times_ns(frames, ...)``: the ground receive time both writers put in their logs;
* ``check_sensor_config(...)``: whether a scenario's accelerometer settings fit the wire.
"""

from __future__ import annotations

import dataclasses
import json
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import cache, lru_cache
from typing import Any

import numpy as np

import telemetry_schemas as ts

from ..errors import UsageError
from .frames import FRAME_BY_KIND, FRAME_TYPES, ClockCorrelation, Frame, SunPulse

MODE_BIT_MEANINGS: dict[int, str] = {
    1: "SRE fed by the sun sensor (sun enabled: the deadband narrows)",
    2: "spin-down thrusters on",
    4: "spin-down finished (thrusters off for good)",
    8: "accelerometers degraded (one alone, or none)",
}
"""Meaning of each bit of the housekeeping ``mode`` code (the onboard software's definition; the
DBC carries only its width, ``wire().mode_bits``, which ``wire()`` checks these bits fit)."""

_WRAPS = re.compile(r"\bwrap", re.IGNORECASE)
"""A DBC signal comment that says its field wraps ("Wrapping 8-bit ...", "wraps at 2^32")."""
_NS_PER_MS = 1_000_000
_NS_PER_US = 1_000


class WireRangeError(UsageError):
    """A value the wire contract cannot carry (a writer refuses it; usually a scenario setting)."""


@dataclass(frozen=True)
class FieldRule:
    """One frame field as the wire carries it.

    json_type: the schema's "integer", "number" or "boolean". minimum / maximum: the schema's
    range (None for booleans). scale / offset: the DBC value signal's (1 / 0 for integers and
    for fields the DBC carries in parts). bits: width of the field's DBC value signal (None for a
    field carried in parts). modulus: 2**bits for a field the DBC says wraps, else None.
    lo / hi: what a value may be: the schema range, widened for a scaled field to the grid's end
    points as raw * scale + offset computes them (16383 * 0.05 = 819.1500000000001 > 819.15).
    """

    kind: str
    field: str
    json_type: str
    minimum: int | float | None
    maximum: int | float | None
    scale: int | float
    offset: int | float
    bits: int | None
    modulus: int | None
    lo: int | float | None
    hi: int | float | None

    @property
    def scaled(self) -> bool:
        """A float on the DBC's scale grid (rounded and saturated by ``grid``)."""
        return self.json_type == "number"

    def holds(self, value: Any) -> bool:
        """True when ``value`` is of the field's JSON type and inside its range (finite)."""
        if self.json_type == "boolean":
            return type(value) is bool
        if type(value) is bool or not isinstance(value, int | float):
            return False
        if self.json_type == "integer" and not isinstance(value, int):
            return False
        return bool(self.lo <= value <= self.hi)  # False for NaN


@dataclass(frozen=True)
class WireContract:
    """The wire facts the rest of the toolkit uses, all read from the contract files."""

    rules: dict[tuple[str, str], FieldRule]
    seq_modulus: int  # acc_sample.seq wraps modulo this (2**8)
    acc_counter_bits: int  # width of the acc1 / acc2 accumulator counts on the wire
    sclk_wrap_ms: int  # the spacecraft clock sclk_ms wraps modulo this (2**32 ticks)
    mode_bits: int  # width of the housekeeping mode code

    def rule(self, kind: str, field: str) -> FieldRule:
        """The rule of one field; KeyError naming it when the contract has no such field."""
        try:
            return self.rules[kind, field]
        except KeyError:
            raise KeyError(f"the wire contract has no field {kind}.{field}") from None

    def kind_rules(self, kind: str) -> tuple[FieldRule, ...]:
        """The rules of every field of ``kind``, in the frame's field order."""
        return tuple(self.rules[kind, f.name] for f in dataclasses.fields(FRAME_BY_KIND[kind]))

    @property
    def wrapping(self) -> tuple[tuple[str, str], ...]:
        """(kind, field) of every field that wraps on the wire."""
        return tuple(key for key, r in self.rules.items() if r.modulus is not None)


@lru_cache(maxsize=1)
def wire() -> WireContract:
    """The contract of the shipped DBC and schemas, built once per process."""
    value_signals: dict[tuple[str, str], Any] = {}
    wrapping_fields: set[str] = set()
    for message in ts.load_dbc().messages:
        kind = ts.message_kind(message)
        for signal in message.signals:
            field, role = ts.signal_field(signal.name)
            if role == "value":
                value_signals[kind, field] = signal
                if signal.comment and _WRAPS.search(signal.comment):
                    wrapping_fields.add(field)  # one field name is one quantity (sclk_ms)
    rules: dict[tuple[str, str], FieldRule] = {}
    for cls in FRAME_TYPES:
        props = json.loads(ts.schema_path(cls.KIND).read_text(encoding="utf-8"))["properties"]
        for name, prop in props.items():
            signal = value_signals.get((cls.KIND, name))
            bits = signal.length if signal is not None else None
            wraps = name in wrapping_fields and bits is not None and prop["type"] == "integer"
            scale = signal.scale if signal is not None else 1
            offset = signal.offset if signal is not None else 0
            lo, hi = prop.get("minimum"), prop.get("maximum")
            if prop["type"] == "number":
                lo = min(lo, round((lo - offset) / scale) * scale + offset)
                hi = max(hi, round((hi - offset) / scale) * scale + offset)
            rules[cls.KIND, name] = FieldRule(
                kind=cls.KIND, field=name, json_type=prop["type"],
                minimum=prop.get("minimum"), maximum=prop.get("maximum"),
                scale=scale, offset=offset, bits=bits,
                modulus=(1 << bits) if wraps else None, lo=lo, hi=hi,
            )
    contract = WireContract(
        rules=rules,
        seq_modulus=_modulus(rules, "acc_sample", "seq"),
        acc_counter_bits=_width(rules, "acc_sample", "acc1"),
        sclk_wrap_ms=_modulus(rules, "acc_sample", "sclk_ms"),
        mode_bits=_width(rules, "housekeeping", "mode"),
    )
    if max(MODE_BIT_MEANINGS) >= 1 << contract.mode_bits:
        raise RuntimeError(f"mode bits {sorted(MODE_BIT_MEANINGS)} do not fit the DBC's "
                           f"{contract.mode_bits}-bit mode signal")
    return contract


def _width(rules: dict[tuple[str, str], FieldRule], kind: str, field: str) -> int:
    bits = rules[kind, field].bits
    if bits is None:
        raise RuntimeError(f"the DBC carries {kind}.{field} in parts: it has no single width")
    return bits


def _modulus(rules: dict[tuple[str, str], FieldRule], kind: str, field: str) -> int:
    modulus = rules[kind, field].modulus
    if modulus is None:
        raise RuntimeError(f"the DBC does not say {kind}.{field} wraps")
    return modulus


# -- the grid ----------------------------------------------------------------------------------


def grid(kind: str, field: str, values: np.ndarray) -> np.ndarray:
    """``values`` of ``kind.field`` as the wire carries them (vectorised ``on_grid``).

    Scaled floats: saturated to the schema range, then round half to even of
    (value - offset) / scale, times scale, plus offset (cantools' arithmetic). Wrapping counters:
    modulo 2**bits. Other fields: returned unchanged (as an array).
    """
    r = wire().rule(kind, field)
    v = np.asarray(values)
    if r.modulus is not None:
        return np.mod(v.astype(np.int64), r.modulus)
    if not r.scaled:
        return v
    v = np.clip(v.astype(float), r.minimum, r.maximum)
    return np.round((v - r.offset) / r.scale) * r.scale + r.offset


@cache
def on_grid_for(kind: str) -> Callable[[Frame], Frame]:
    """The scalar twin of ``grid`` for one kind (about 5 us a frame; the simulator's hot path)."""
    scaled = [(r.field, r.minimum, r.maximum, r.scale, r.offset)
              for r in wire().kind_rules(kind) if r.scaled]
    wrapping = [(r.field, r.modulus) for r in wire().kind_rules(kind) if r.modulus is not None]
    replace = dataclasses.replace

    def on_grid_kind(frame: Frame) -> Frame:
        changes: dict[str, Any] = {}
        for name, modulus in wrapping:
            changes[name] = int(getattr(frame, name)) % modulus
        for name, lo, hi, scale, offset in scaled:
            value = getattr(frame, name)
            if value < lo:
                value = lo
            if value > hi:
                value = hi
            changes[name] = float(round((value - offset) / scale) * scale + offset)
        return replace(frame, **changes)

    return on_grid_kind


def on_grid(frame: Frame) -> Frame:
    """``frame`` with every value as the wire carries it (the rules of ``grid``)."""
    return on_grid_for(frame.KIND)(frame)


# -- range checks ------------------------------------------------------------------------------


def violation(frame: Frame) -> tuple[str, Any] | None:
    """(field, value) of the first field of ``frame`` the contract cannot carry, or None."""
    for r in wire().kind_rules(frame.KIND):
        value = getattr(frame, r.field)
        if not r.holds(value):
            return r.field, value
    return None


def describe(kind: str, field: str, value: Any) -> str:
    """One line naming the frame kind, the field, the value and the range the wire allows."""
    r = wire().rule(kind, field)
    allowed = "a boolean" if r.json_type == "boolean" else \
        f"{r.json_type} {r.minimum}..{r.maximum}"
    shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:37] + "..."
    return f"{kind}.{field} = {shown} is outside the wire contract ({allowed})"


def check_frame(frame: Frame) -> None:
    """Raise ``WireRangeError`` (one line) when a field of ``frame`` is outside the contract."""
    bad = violation(frame)
    if bad is not None:
        raise WireRangeError(describe(frame.KIND, *bad))


def check_sensor_config(acc_counter_bits: int,
                        stuck_bits: Iterable[tuple[int, int]] = ()) -> None:
    """Raise ``UsageError`` (one line) when accelerometer settings make counts the wire cannot
    carry.

    acc_counter_bits: the accumulators' width (``sensors.acc_counter_bits``): counts reach
    2**acc_counter_bits - 1. stuck_bits: (mask, value) of each stuck-bits fault, which forces
    ``value & mask`` into the count.
    """
    wire_bits = wire().acc_counter_bits
    top = wire().rule("acc_sample", "acc1").maximum
    if acc_counter_bits > wire_bits:
        raise UsageError(
            f"sensors.acc_counter_bits = {acc_counter_bits}: counts up to "
            f"{(1 << acc_counter_bits) - 1} exceed the wire's acc_sample.acc1/acc2 maximum {top} "
            f"({wire_bits} bits)")
    for mask, value in stuck_bits:
        if value & mask > top:
            raise UsageError(
                f"acc_stuck_bits mask {mask} / value {value}: forces counts above the wire's "
                f"acc_sample.acc1/acc2 maximum {top} ({wire_bits} bits)")


# -- ground receive time -----------------------------------------------------------------------


def receive_times_ns(frames: Sequence[Frame], *, latency_ns: int, edge_ms: bool) -> list[int]:
    """Ground receive time of each frame, ns since the Unix epoch (the writers' log times).

    UTC of the frame's SCLK by the clock correlation in force (the latest one seen, or the first
    one of the stream for frames before it; across an SCLK wrap the nearest SCLK is meant), plus
    ``latency_ns``, never below 0. Without any clock correlation the SCLK itself is taken as time
    since the epoch. A sun pulse's clock is its leading edge, floored to its SCLK ms when
    ``edge_ms`` (the CAN writer's choice since v1, kept so recordings stay byte-identical).
    """
    wrap_ns = wire().sclk_wrap_ms * _NS_PER_MS
    half = wrap_ns // 2

    def clock_ns(frame: Frame) -> int:
        if type(frame) is SunPulse:
            if edge_ms:
                return frame.edge_us // 1000 * _NS_PER_MS
            return frame.edge_us * _NS_PER_US
        return frame.sclk_ms * _NS_PER_MS

    corr = next((f for f in frames if type(f) is ClockCorrelation), None)
    if corr is None:
        return [max(0, clock_ns(f) + latency_ns) for f in frames]
    out = []
    base_ns, base_utc = corr.sclk_ms * _NS_PER_MS, corr.utc_ns
    for frame in frames:
        if type(frame) is ClockCorrelation:
            base_ns, base_utc = frame.sclk_ms * _NS_PER_MS, frame.utc_ns
        delta = (clock_ns(frame) - base_ns + half) % wrap_ns - half
        out.append(max(0, base_utc + delta + latency_ns))
    return out

