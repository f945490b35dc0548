"""Snapshot and restore of the SDANC's whole internal state, as IEEE-754 doubles.

``snapshot(ctl)`` turns everything the controller remembers after a cycle into a flat tuple of
float64; ``restore(ctl, values, sclk_ms)`` puts it back into a controller built with the same
parameters and tunables, so that stepping it from the next cycle on gives outputs bit-identical to
the controller the snapshot was taken from. This is what the ``sdanc_state`` telemetry carries for
an exact rerun resynchronisation on the ground.

Encoding (``LAYOUT``, in order): every remembered value of every part, one double each
(integers and counts exactly, they stay far below 2**53; booleans as 0.0 / 1.0; an absent value,
``None``, as NaN, which no present value of these fields ever is). Element 0 is the snapshot's
own length (a receiver checks it before anything else); the time origin travels as the elapsed
clock ``sclk_ms - t0_ms`` of the snapshot's cycle, so the receiver may run on another clock
(the ground's continuous one) and sets its origin from the clock it gives that cycle. The
accelerometer common-mode history is a ring of ``acc_disagree_window`` entries, so the length
depends on that tunable (``snapshot_length``). Not carried: the text of the last accelerometer
drop reason (a diagnostic no output depends on) and the gain tables (built from the parameters).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

NAN = math.nan
HIST_TYPES = (float, int, float, float, float, int, int, int)
"""Types of one entry of ``AccRead.hist``: common mode, differential, omega_x_hat, path, drift,
count 1, count 2, fired ms."""
SUN_TIMES = 3
"""``SunChain.times`` keeps the last three leading edges."""


def _opt(x: float | None) -> float:
    return NAN if x is None else float(x)


def _unopt(x: float) -> float | None:
    return None if math.isnan(x) else x


def _int(x: float) -> int:
    if not math.isfinite(x):
        raise ValueError(f"snapshot integer value {x}")
    return int(x)


# one codec per value type: (width, encode(value) -> list of float, decode(list) -> value)
_FLOAT = (1, lambda v: [float(v)], lambda w: w[0])
_OPT = (1, lambda v: [_opt(v)], lambda w: _unopt(w[0]))
_INT = (1, lambda v: [float(v)], lambda w: _int(w[0]))
_BOOL = (1, lambda v: [1.0 if v else 0.0], lambda w: w[0] != 0.0)


def _pair(codec: tuple) -> tuple:
    width, enc, dec = codec
    return (2 * width, lambda v: [x for item in v for x in enc(item)],
            lambda w: [dec(w[:width]), dec(w[width:])])


_TIMES = (SUN_TIMES, lambda v: [float(t) for t in v] + [NAN] * (SUN_TIMES - len(v)),
          lambda w: [t for t in w if not math.isnan(t)])

# (part of the controller, attribute, codec); "" is the controller itself
LAYOUT: tuple[tuple[str, str, tuple], ...] = (
    ("", "t_prev", _FLOAT),
    ("", "y_prev", _FLOAT),
    ("", "cmd_thruster", _INT),
    ("", "cmd_on_ms", _INT),
    ("", "zcd_count", _INT),
    ("acc", "prev", _pair(_INT)),
    ("acc", "count", _pair(_INT)),
    ("acc", "fired_ms", _INT),
    ("acc", "good", _pair(_BOOL)),
    ("acc", "frozen_path", _pair(_INT)),
    ("acc", "hist_i", _INT),
    ("acc", "over", _INT),
    ("acc", "source", _INT),
    ("acc", "_init", _BOOL),
    ("tre", "x1", _FLOAT),
    ("tre", "x2", _FLOAT),
    ("tre", "x3", _FLOAT),
    ("tre", "x4", _FLOAT),
    ("tre", "residual", _FLOAT),
    ("zcd", "sign", _INT),
    ("zcd", "prev_t", _FLOAT),
    ("zcd", "prev_x", _OPT),
    ("zcd", "candidate", _OPT),
    ("zcd", "last", _OPT),
    ("zcd", "count", _INT),
    ("zcd", "broken", _BOOL),
    ("zcd", "contiguous", _BOOL),
    ("sre", "t_ev", _FLOAT),
    ("sre", "w_ev", _FLOAT),
    ("sre", "t_a", _FLOAT),
    ("sre", "w_a", _FLOAT),
    ("sre", "alpha", _FLOAT),
    ("sre", "alpha_on", _FLOAT),
    ("sre", "alpha_prev", _FLOAT),
    ("sre", "theta_a", _FLOAT),
    ("sre", "learn", _BOOL),
    ("sre", "last_e", _FLOAT),
    ("sre", "n_updates", _INT),
    ("sre", "has_ref", _BOOL),
    ("sre", "n_acq", _INT),
    ("events", "source", _INT),
    ("events", "last_accept", _FLOAT),
    ("events", "valid", _BOOL),
    ("events", "sun_count", _INT),
    ("events.sun", "times", _TIMES),
    ("events.sun", "consistent", _INT),
    ("events.zcd", "prev_time", _OPT),
    ("events.zcd", "prev_mid", _OPT),
    ("events.zcd", "last_interval", _FLOAT),
    ("events.zcd", "consistent", _INT),
    ("events.zcd", "referenced", _BOOL),
    ("ncl", "db", _FLOAT),
    ("ncl", "sun", _BOOL),
    ("spin", "on", _BOOL),
    ("spin", "finished", _BOOL),
)
HEADER = 2
"""Elements before ``LAYOUT``: the snapshot length and the elapsed clock of its cycle, ms."""
FIXED_LENGTH = HEADER + sum(codec[0] for _, _, codec in LAYOUT)
"""Doubles of a snapshot without the accelerometer history."""


def snapshot_length(window: int) -> int:
    """Doubles in a snapshot of a controller whose common-mode window is ``window`` cycles."""
    return FIXED_LENGTH + len(HIST_TYPES) * window


def _part(ctl: Any, path: str) -> Any:
    obj = ctl
    for name in path.split(".") if path else ():
        obj = getattr(obj, name)
    return obj


def snapshot(ctl: Any, last_sclk_ms: int) -> tuple[float, ...]:
    """The whole state of ``ctl`` (an ``Sdanc`` that has stepped at least one cycle, the last at
    ``last_sclk_ms``) as doubles."""
    if ctl.t0_ms is None:
        raise ValueError("snapshot needs a stepped cycle (the time origin)")
    out: list[float] = [NAN, float(last_sclk_ms - ctl.t0_ms)]
    for path, attr, (_, enc, _) in LAYOUT:
        out.extend(enc(getattr(_part(ctl, path), attr)))
    for entry in ctl.acc.hist:
        out.extend([NAN] * len(HIST_TYPES) if entry is None else [float(x) for x in entry])
    out[0] = float(len(out))
    return tuple(out)


def restore(ctl: Any, values: Sequence[float], sclk_ms: int) -> None:
    """Put ``values`` (a ``snapshot``) into ``ctl``; ``sclk_ms`` is the snapshot's cycle on the
    clock ``ctl`` will be stepped with from now on (the time origin is set from it).

    Raises ValueError when the length does not match this controller (another window) or the
    snapshot is damaged (a NaN where the layout has no optional value).
    """
    window = len(ctl.acc.hist)
    n = snapshot_length(window)
    if len(values) != n or values[0] != float(n):
        raise ValueError(f"snapshot of {len(values)} doubles (says {values[0] if values else 0}); "
                         f"this controller's has {n}")
    v = [float(x) for x in values]
    elapsed = v[1]
    if not math.isfinite(elapsed):
        raise ValueError("snapshot without its elapsed clock")
    if v[HEADER] != elapsed / 1000.0:  # t_prev is the elapsed clock in s, exactly (Sdanc.step)
        raise ValueError(f"snapshot's clocks disagree: {elapsed!r} ms elapsed, t_prev "
                         f"{v[HEADER]!r} s")
    decoded: list[tuple[Any, str, Any]] = []
    i = HEADER
    for path, attr, (width, _, dec) in LAYOUT:
        chunk = v[i:i + width]
        i += width
        if dec is not _OPT[2] and dec is not _TIMES[2] and any(map(math.isnan, chunk)):
            raise ValueError(f"snapshot value {path or 'sdanc'}.{attr} is NaN")
        decoded.append((_part(ctl, path), attr, dec(chunk)))
    hist: list = []
    w = len(HIST_TYPES)
    for j in range(window):
        chunk = v[i + j * w:i + (j + 1) * w]
        hist.append(None if math.isnan(chunk[0]) else _typed(chunk, HIST_TYPES))
    for obj, attr, value in decoded:
        setattr(obj, attr, value)
    ctl.acc.hist = hist
    ctl.t0_ms = int(sclk_ms) - int(elapsed)


def _typed(chunk: Sequence[float], types: Sequence[Callable[[float], Any]]) -> tuple:
    return tuple(t(x) for t, x in zip(types, chunk, strict=True))
