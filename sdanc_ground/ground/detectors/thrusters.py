"""thruster_min_on_time and thruster_anomaly: axial commands below the minimum on-time, and
firings without their commanded effect (the effect is ``PassAnalysis.firing``)."""

from __future__ import annotations

from ..events import Anomaly, events_from_state
from .registry import severity
from .view import DetectionView


def detect(view: DetectionView) -> list[Anomaly]:
    """Short onboard commands, then the windows whose firings clearly fell short (two in a row)."""
    cyc, t, cfg, an = view.cycles, view.t, view.configs.thrusters, view.analysis
    limit_ms = view.params.min_on_s * 1000.0
    # 1e-9 ms: a command of exactly the minimum is not short
    short = (cyc.axial_on_ms > 0) & (cyc.axial_on_ms < limit_ms - 1e-9)
    out = events_from_state(
        t, short, kind="thruster_min_on_time", severity=severity("thruster_min_on_time"),
        persistence_s=0.0,
        summary=lambda i, j: f"{int(short[i:j].sum())} axial command(s) below the "
        f"{limit_ms:g} ms minimum on-time",
        evidence=lambda i, j: {"commands": int(short[i:j].sum()),
                               "shortest_ms": int(cyc.axial_on_ms[i:j][short[i:j]].min()),
                               "minimum_ms": limit_ms},
        merge_gap_s=cfg.min_on_merge_gap_s,
    )
    eff = an.firing
    bad = (eff.response_scale > 0) & an.broken

    def ratio(i: int, j: int) -> float:
        return float(eff.gain[i:j].mean())

    out += events_from_state(
        eff.t_start, bad, kind="thruster_anomaly", severity=severity("thruster_anomaly"),
        persistence_s=0.0,
        summary=lambda i, j: f"axial firings had {ratio(i, j):+.2f} times their commanded effect "
        "on the transverse rate " + ("(wrong sign)" if ratio(i, j) < cfg.wrong_sign_ratio
                                     else "(missing)"),
        evidence=lambda i, j: {"effect_ratio": round(ratio(i, j), 3),
                               "sigma": round(float(eff.sigma[i:j].mean()), 3),
                               "firings": int(eff.firings[i:j].sum())},
        span=lambda i, j: (float(eff.t_start[i]), float(eff.t_end[j - 1])),
    )
    return out
