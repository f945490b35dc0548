"""Frames lost per kind: what the spacecraft sent against what the ground kept.

For every kind ``kept + lost = sent`` where the loss can be inferred, and ``lost`` is None
(unknown) where it cannot:

* ``acc_sample``: one per control cycle; lost are the cycles of the telemetry gaps of the
  timeline (filled cycles, and the counter's count across a break of the grid);
* ``housekeeping``: on its own cadence of cycles (the most common step between the cycles that
  have one); lost are the slots of that cadence with none, in gaps or damaged (unknown across
  a break of the grid);
* ``sun_pulse``: the telemetered ``sun_count`` (sun pulses the onboard event chain accepted)
  across each gap, minus the pulses received between the same two housekeeping frames;
* ``zero_crossing`` (not a frame: the onboard ZCD events): the telemetered ``zcd_count`` over
  the pass; lost are those it counted across the gaps;
* ``sdanc_state`` (schema 1.1.0; counted in snapshots, not words): on its own cadence of cycles
  (the most common step between complete snapshots); lost are the slots of that cadence without
  a complete one (in gaps, or incomplete), unknown across a break of the grid or with fewer than
  two complete snapshots (none in a schema-1.0.0 recording: nothing sent);
* every other kind (sent on change or on command): nothing lost without a gap, else unknown.

A discontinuity that loses nothing (a clock step, a counter jump, a repaired field, a duplicate)
counts nothing.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..telemetry.contract import wire
from .cycles import PassCycles
from .events import runs

OTHER_KINDS = ("axial_command", "spin_thrusters", "clock_correlation")
"""Frame kinds with no cadence or counter to infer their loss from."""


@dataclass(frozen=True)
class KindLoss:
    """kept: frames (or events) of the kind the ground has; lost: sent but missing (None:
    unknown); inferred_from: how ``sent`` is known."""

    kind: str
    kept: int
    lost: int | None
    inferred_from: str

    @property
    def sent(self) -> int | None:
        return None if self.lost is None else self.kept + self.lost

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``lost`` and ``sent`` are the string "unknown" where not inferable."""
        unknown = "unknown"
        return {"kept": self.kept, "lost": unknown if self.lost is None else self.lost,
                "sent": unknown if self.sent is None else self.sent,
                "inferred_from": self.inferred_from}


def _unwrapped(values: np.ndarray, modulus: int) -> np.ndarray:
    """A wrapping counter's finite values, unwrapped (each step taken modulo ``modulus``)."""
    v = values.astype(np.int64)
    steps = np.mod(np.diff(v), modulus)
    return np.concatenate(([0], np.cumsum(steps)))


def _counter_loss(cycles: PassCycles, field: str, gaps: list[tuple[int, int]],
                  received: np.ndarray | None) -> tuple[int, int] | None:
    """(sent over the pass, lost across the gaps) of a housekeeping event counter; None when a
    gap has no housekeeping on one side. ``received``: events the ground got per cycle (their
    count between the two housekeeping frames around a gap is subtracted), or None."""
    values = getattr(cycles.onboard, field)
    have = np.flatnonzero(np.isfinite(values))
    if len(have) < 2:
        return None
    modulus = wire().rule("housekeeping", field).modulus
    if modulus is None:
        raise ValueError(f"housekeeping field {field!r} is not a wrapping counter")
    count = _unwrapped(values[have], modulus)
    lost = 0
    cum = None if received is None else np.cumsum(received)
    for a, b in gaps:
        i0 = int(np.searchsorted(have, a)) - 1
        i1 = int(np.searchsorted(have, b))
        if i0 < 0 or i1 >= len(have):
            return None
        sent = int(count[i1] - count[i0])
        got = 0 if cum is None else int(cum[have[i1]] - cum[have[i0]])
        lost += max(sent - got, 0)
    return int(count[-1]), lost


def _cadence_loss(kind: str, at: np.ndarray, n: int, broken: bool, incomplete: int = 0,
                  send_cycles: int = 0) -> KindLoss:
    """Loss of a kind sent on a cadence of cycles, kept at cycles ``at`` of a pass of ``n``
    cycles; ``incomplete``: received but unusable (a ``sent`` without a cadence);
    ``send_cycles``: the cycles one takes to arrive after its own (a slot later than that
    before the end was still being sent when the recording ended: not counted)."""
    if len(at) < 2:
        lost = 0 if not len(at) and not incomplete else None
        return KindLoss(kind, len(at), lost, "fewer than two frames")
    period = Counter(np.diff(at).tolist()).most_common(1)[0][0]
    slots = len(range(int(at[0]) % period, n - send_cycles, period))
    return KindLoss(kind, len(at), None if broken else max(slots - len(at), 0),
                    f"its cadence of {period} cycles")


def loss_by_kind(cycles: PassCycles, kept_by_kind: dict[str, int]) -> tuple[KindLoss, ...]:
    """The loss of every frame kind of a pass. ``kept_by_kind``: frames decoded per kind (for
    the kinds whose loss is not inferred)."""
    gaps = runs(cycles.filled)
    breaks = [e for e in cycles.events if e.kind == "telemetry_gap" and e.frame >= 0
              and e.cycles_missing and not cycles.filled[max(e.cycle - 1, 0)]]
    broken = sum(e.cycles_missing for e in breaks)
    out = [KindLoss("acc_sample", int((~cycles.filled).sum()),
                    int(cycles.filled.sum()) + broken, "the control-cycle timeline")]

    hk_at = np.flatnonzero(np.isfinite(cycles.onboard.spin_rate_hat))
    if len(hk_at) >= 2:
        period = Counter(np.diff(hk_at).tolist()).most_common(1)[0][0]
        slots = len(range(int(hk_at[0]) % period, cycles.n, period))
        lost = max(slots - len(hk_at), 0)
        out.append(KindLoss("housekeeping", len(hk_at), None if breaks else lost,
                            f"its cadence of {period} cycles"))
    else:
        out.append(KindLoss("housekeeping", len(hk_at), None, "fewer than two frames"))

    pulses = np.array([len(p) for p in cycles.pulses], dtype=np.int64)
    sun = _counter_loss(cycles, "sun_count", gaps, pulses) if not breaks else None
    out.append(KindLoss("sun_pulse", int(len(cycles.sun_edges_us)),
                        None if sun is None else sun[1], "the telemetered sun_count"))
    zcd = _counter_loss(cycles, "zcd_count", gaps, None) if not breaks else None
    out.append(KindLoss("zero_crossing", 0 if zcd is None else zcd[0] - zcd[1],
                        None if zcd is None else zcd[1], "the telemetered zcd_count"))
    snaps = np.array([k for k, _ in cycles.snapshots], dtype=np.int64)
    out.append(_cadence_loss("sdanc_state", snaps, cycles.n, bool(breaks),
                             cycles.snapshots_incomplete, cycles.snapshot_send_cycles))
    for kind in OTHER_KINDS:
        out.append(KindLoss(kind, int(kept_by_kind.get(kind, 0)),
                            None if gaps or breaks else 0, "no loss without a gap"))
    return tuple(out)
