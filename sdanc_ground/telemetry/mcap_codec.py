"""The JSON <-> frame codec of the MCAP channels: one encoder and one decoder per frame kind.

It knows nothing of MCAP records (framing, chunks and loss accounting are ``mcap_reader``'s and
``mcap_writer``'s): it turns the frames of one kind into JSON message texts, and the texts of one
channel back into frames, checking every value against the wire contract (``contract``) both
ways. The writer refuses a value the contract cannot carry (``WireRangeError``, one line naming
kind, field and value); the reader reports it as damage and drops that frame.

Messages are JSON objects built from per-kind templates (no ``dataclasses.asdict``, no per-message
``json.dumps``): integers as JSON integers, floats as Python's shortest exact repr (so a JSON
round trip gives the same float), booleans as ``true``/``false``. Decoding parses one channel's
messages of a chunk with a single ``json.loads`` and falls back to one message at a time only when
something in the batch is wrong, so that each damaged message is reported on its own.
The batch is parsed with orjson straight into columns (numpy arrays, one per field); the one
message at a time fallback is the reference (``json.loads``) and decides every damaged case.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from operator import attrgetter

import numpy as np
import orjson

from . import contract
from .columns import DTYPES
from .contract import WireRangeError
from .frames import Frame
from .mcap_channels import ChannelSpec

_JSON_BOOL = ("false", "true")
_EXACT = {"integer": int, "number": float, "boolean": bool}
_ACCEPTED = {"integer": (int,), "number": (float, int), "boolean": (bool,)}
_DECODE_ERRORS = (ValueError, RecursionError)
"""What ``json.loads`` raises for bad bytes: malformed text (ValueError, incl. invalid UTF-8) or
nesting deeper than the interpreter's recursion limit (RecursionError)."""


@dataclass(frozen=True)
class MessageDamage:
    """One message that could not become a frame: issue kind, why, and its SCLK when known."""

    kind: str
    detail: str
    sclk_ms: int | None = None


# -- encoding ----------------------------------------------------------------------------------


def encode_texts(frames: Sequence[Frame], kinds: list[int],
                 specs: tuple[ChannelSpec, ...]) -> list[bytes]:
    """The JSON text of every frame (``kinds[i]`` indexes ``specs``), in stream order.

    Raises TypeError for a field of the wrong Python type and ``WireRangeError`` for a value the
    wire contract cannot carry (out of range, non-finite).
    """
    per_kind: list[list[Frame]] = [[] for _ in specs]
    for frame, k in zip(frames, kinds, strict=True):
        per_kind[k].append(frame)
    encoded = [_encode_kind(spec, group) if group else []
               for spec, group in zip(specs, per_kind, strict=True)]
    nexts = [iter(e).__next__ for e in encoded]
    return [nexts[k]() for k in kinds]


def _encode_kind(spec: ChannelSpec, group: list[Frame]) -> list[bytes]:
    getter = attrgetter(*spec.fields)
    rows = list(map(getter, group)) if len(spec.fields) > 1 else [(v,) for v in map(getter, group)]
    return encode_fields(spec, [list(col) for col in zip(*rows, strict=True)])


def encode_fields(spec: ChannelSpec, columns: list[list]) -> list[bytes]:
    """The JSON texts of the frames of one kind given as columns (Python values, one list per
    field of ``spec.fields``), checked as ``encode_texts`` checks them."""
    template = "{" + ",".join(
        f'"{name}":' + ("%r" if t == "number" else "%s" if t == "boolean" else "%d")
        for name, t in zip(spec.fields, spec.json_types, strict=True)
    ) + "}"
    columns = [_check_column(spec.kind, name, jtype, col)
               for name, jtype, col in zip(spec.fields, spec.json_types, columns, strict=True)]
    return [(template % row).encode() for row in zip(*columns, strict=True)]


def _check_column(kind: str, name: str, jtype: str, col: list) -> list:
    """Validate one field over all frames of a kind; return it ready for the template."""
    types = set(map(type, col))
    if jtype == "boolean":
        if not types <= {bool}:
            raise TypeError(f"write_mcap: {kind}.{name} must be bool, got "
                            f"{sorted(map(str, types))}")
        return list(map(_JSON_BOOL.__getitem__, col))
    if jtype == "integer":
        if not types <= {int}:
            if bool in types or any(not hasattr(t, "__index__") for t in types):
                raise TypeError(f"write_mcap: {kind}.{name} must be int, got "
                                f"{sorted(map(str, types))}")
            col = [int(v) for v in col]  # numpy integers
    elif not types <= {float}:
        if bool in types or any(not hasattr(t, "__float__") for t in types):
            raise TypeError(f"write_mcap: {kind}.{name} must be float, got "
                            f"{sorted(map(str, types))}")
        col = [float(v) for v in col]  # ints, numpy floats: repr must be a plain float repr
    if not _column_holds(contract.wire().rule(kind, name), col):
        rule = contract.wire().rule(kind, name)
        bad = next(v for v in col if not rule.holds(v))
        raise WireRangeError(f"write_mcap: {contract.describe(kind, name, bad)}")
    return col


def _column_holds(rule: contract.FieldRule, col: list) -> bool:
    """True when every value of a numeric column (of the right type) is inside the contract."""
    if not col:
        return True
    if rule.json_type == "number" and not all(map(math.isfinite, col)):
        return False  # a NaN or an infinity: min / max would not see it
    return bool(rule.lo <= min(col) and max(col) <= rule.hi)


# -- decoding ----------------------------------------------------------------------------------


def decode_columns(spec: ChannelSpec, datas: list[bytes], times: list[int], where: str
                   ) -> tuple[dict[str, np.ndarray], np.ndarray | None, list[MessageDamage]]:
    """Columns of one channel's decodable messages, which messages they are, and the damage.

    Returns (field -> array over the kept messages, boolean mask over ``datas`` of the kept ones
    or None when every message was kept, damage). times: each message's log_time (for the damage
    report); where: the place of the batch.
    """
    cols = _batch_columns(spec, datas)
    if cols is not None:
        return cols, None, []
    frames: list[Frame | None] = []
    damage: list[MessageDamage] = []
    for data, log_time in zip(datas, times, strict=True):
        frame, bad = _decode_one(spec, data, f"{spec.topic} message at log_time {log_time} "
                                              f"({where})")
        frames.append(frame)
        if bad is not None:
            damage.append(bad)
    kept = [f for f in frames if f is not None]
    dtypes = DTYPES[spec.kind]
    out = {name: np.fromiter(map(attrgetter(name), kept), dtypes[name], len(kept))
           for name in spec.fields}
    return out, np.fromiter((f is not None for f in frames), bool, len(frames)), damage


def _batch_columns(spec: ChannelSpec, datas: list[bytes]) -> dict[str, np.ndarray] | None:
    """The columns of a batch in which every message is intact, else None (then each message is
    decoded on its own): every object has every field, of the exact JSON type, in the contract."""
    try:
        objs = orjson.loads(b"[" + b",".join(datas) + b"]")
    except orjson.JSONDecodeError:
        return None
    if len(objs) != len(datas) or not set(map(type, objs)) <= {dict}:
        return None
    try:
        lists = [[o[name] for o in objs] for name in spec.fields]
    except KeyError:
        return None
    dtypes = DTYPES[spec.kind]
    out = {}
    for name, jtype, col in zip(spec.fields, spec.json_types, lists, strict=True):
        if not set(map(type, col)) <= {_EXACT[jtype]}:
            return None
        if jtype != "boolean" and not _column_holds(contract.wire().rule(spec.kind, name), col):
            return None
        out[name] = np.array(col, dtype=dtypes[name]) if col else np.empty(0, dtypes[name])
    return out


def _decode_one(spec: ChannelSpec, data: bytes, what: str
                ) -> tuple[Frame | None, MessageDamage | None]:
    try:
        obj = json.loads(data)
    except RecursionError:
        return None, MessageDamage("garbage", f"{what}: JSON nested too deeply")
    except ValueError as exc:
        return None, MessageDamage("garbage", f"{what}: not JSON ({str(exc)[:80]})")
    if not isinstance(obj, dict):
        return None, MessageDamage("wrong_length",
                                   f"{what}: a JSON {type(obj).__name__}, not an object")
    sclk = obj.get("sclk_ms")
    sclk = sclk if type(sclk) is int and 0 <= sclk < contract.wire().sclk_wrap_ms else None
    missing = [name for name in spec.fields if name not in obj]
    if missing:
        return None, MessageDamage("wrong_length", f"{what}: lacks {', '.join(missing)}", sclk)
    values = []
    for name, jtype in zip(spec.fields, spec.json_types, strict=True):
        value = obj[name]
        if type(value) not in _ACCEPTED[jtype]:
            return None, MessageDamage(
                "wrong_length",
                f"{what}: {name} is a JSON {type(value).__name__}, the schema says {jtype}", sclk)
        if not contract.wire().rule(spec.kind, name).holds(value):  # before float(): 2**2000
            return None, MessageDamage(
                "out_of_range", f"{what}: {contract.describe(spec.kind, name, value)}", sclk)
        values.append(float(value) if jtype == "number" else value)
    return spec.cls(*values), None
