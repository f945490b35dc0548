"""Named, documented tunables: one way to declare a threshold and one way to override it.

Every threshold or tunable of a detector, an estimator or the controller is a field of a frozen
dataclass declared with :func:`setting`, which records its reason, unit and valid range. The
same metadata serves three users:

- ``--set prefix.field=value`` goes through :func:`override`, which checks the value's type,
  finiteness and range and names the key in a one-line :class:`~sdanc_ground.errors.UsageError`;
- ``sdanc-ground detectors`` (and docs) list the fields with :func:`describe`;
- the scenario schema takes defaults and ranges from the parameter dataclasses.

Example::

    @dataclass(frozen=True)
    class MyConfig:
        limit_w: float = setting(2.5, "the paper's stability limit", unit="W", lo=0.0)
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .errors import UsageError


@dataclass(frozen=True)
class SettingInfo:
    """What :func:`describe` reports of one field."""

    name: str
    default: Any
    kind: str
    unit: str
    reason: str
    lo: float | None
    hi: float | None
    choices: tuple[str, ...] | None


def setting(default: Any, reason: str, *, unit: str = "", lo: float | None = None,
            hi: float | None = None, choices: tuple[str, ...] | None = None) -> Any:
    """A dataclass field with a default, a one-line reason, a unit and an inclusive range."""
    meta = {"reason": reason, "unit": unit, "lo": lo, "hi": hi, "choices": choices}
    if isinstance(default, list | dict | set):
        raise TypeError("mutable defaults are not allowed in a setting; use a tuple")
    return dataclasses.field(default=default, metadata={"setting": meta})


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _kind(hint: Any) -> type:
    """The scalar type a field holds (``float | None`` -> float)."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        hint = next(a for a in typing.get_args(hint) if a is not type(None))
    return hint if isinstance(hint, type) else type(hint)


def describe(cls: type) -> list[SettingInfo]:
    """The settings of a dataclass type, in declaration order (fields without metadata too)."""
    hints = _hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        meta = f.metadata.get("setting", {})
        default = f.default if f.default is not dataclasses.MISSING else None
        out.append(SettingInfo(f.name, default, _kind(hints[f.name]).__name__,
                               meta.get("unit", ""), meta.get("reason", ""), meta.get("lo"),
                               meta.get("hi"), meta.get("choices")))
    return out


def coerce(key: str, value: Any, kind: type, meta: Mapping[str, Any]) -> Any:
    """``value`` (a string from the command line, or a TOML scalar) as ``kind``, checked.

    Raises UsageError naming ``key`` for a wrong type, a non-finite number or a value outside the
    field's range or choices.
    """
    if kind is bool:
        if isinstance(value, bool):
            out: Any = value
        elif isinstance(value, str) and value.lower() in ("true", "false"):
            out = value.lower() == "true"
        else:
            raise UsageError(f"{key}: expected true or false, got {value!r}")
    elif kind in (int, float):
        if isinstance(value, bool):
            raise UsageError(f"{key}: expected a number, got {value!r}")
        try:
            number = float(value) if kind is float else _to_int(value)
        except (TypeError, ValueError, OverflowError):
            raise UsageError(f"{key}: expected {'an integer' if kind is int else 'a number'}, "
                             f"got {value!r}") from None
        if kind is float and not math.isfinite(number):
            raise UsageError(f"{key}: expected a finite number, got {value!r}")
        lo, hi = meta.get("lo"), meta.get("hi")
        if (lo is not None and number < lo) or (hi is not None and number > hi):
            raise UsageError(f"{key}: {value!r} is outside [{lo if lo is not None else '-inf'}, "
                             f"{hi if hi is not None else 'inf'}]")
        out = number
    elif kind is str:
        if not isinstance(value, str):
            raise UsageError(f"{key}: expected a string, got {value!r}")
        out = value
    else:
        raise UsageError(f"{key}: cannot be set from the command line")
    choices = meta.get("choices")
    if choices is not None and out not in choices:
        raise UsageError(f"{key}: {out!r} is not one of {', '.join(map(str, choices))}")
    return out


def _to_int(value: Any) -> int:
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        if not value.is_integer():
            raise ValueError(value)
        return int(value)
    return int(str(value), 0)


def override(instance: Any, values: Mapping[str, Any], prefix: str) -> Any:
    """A copy of the dataclass ``instance`` with ``values`` (field name -> value) applied.

    Each value is checked by :func:`coerce`; an unknown field raises UsageError that names
    ``prefix.field`` and lists the known ones.
    """
    cls = type(instance)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = _hints(cls)
    changes = {}
    for name, value in values.items():
        key = f"{prefix}.{name}" if prefix else name
        if name not in fields:
            raise UsageError(f"unknown key '{key}'; known: {', '.join(fields)}")
        if isinstance(value, Mapping):
            raise UsageError(f"{key}: expected a value, got a table")
        meta = fields[name].metadata.get("setting", {})
        changes[name] = coerce(key, value, _kind(hints[name]), meta)
    return dataclasses.replace(instance, **changes)
