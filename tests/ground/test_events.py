"""Per-sample state to events: persistence, merging, the one record shape."""

import numpy as np
import pytest

from sdanc_ground.ground.events import Anomaly, events_from_state, runs, severity_rank


def test_runs():
    assert runs(np.array([0, 1, 1, 0, 1], dtype=bool)) == [(1, 3), (4, 5)]
    assert runs(np.zeros(3, dtype=bool)) == []
    assert runs(np.ones(2, dtype=bool)) == [(0, 2)]


def _events(state, persistence, merge=0.0):
    t = np.arange(len(state)) * 0.5
    return events_from_state(
        t, np.array(state, dtype=bool), kind="telemetry_gap", severity="warning",
        persistence_s=persistence, summary=lambda i, j: f"{i}-{j}",
        evidence=lambda i, j: {"n": j - i}, merge_gap_s=merge)


def test_persistence_drops_short_runs():
    ev = _events([0, 1, 0, 1, 1, 1, 0], persistence=1.5)
    assert [(e.t_start, e.t_end, e.evidence["n"]) for e in ev] == [(1.5, 2.5, 3)]


def test_merge_gap_joins_runs():
    ev = _events([1, 1, 0, 1, 1, 0, 0, 0, 1], persistence=0.0, merge=1.0)
    assert [(e.t_start, e.t_end) for e in ev] == [(0.0, 2.0), (4.0, 4.0)]


def test_record_shape_is_checked():
    with pytest.raises(ValueError):
        Anomaly("not_a_kind", "warning", 0, 1, "x")
    with pytest.raises(ValueError):
        Anomaly("telemetry_gap", "fatal", 0, 1, "x")
    a = Anomaly("telemetry_gap", "critical", 0, 1, "x", {"k": 1})
    assert set(a.to_dict()) == {"kind", "severity", "t_start", "t_end", "summary", "evidence"}
    assert severity_rank("info") < severity_rank("warning") < severity_rank("critical")


def test_span_sample_duration_and_run_severity():
    t = np.arange(6) * 1.0
    ev = events_from_state(
        t, np.array([1, 1, 0, 0, 1, 0], dtype=bool), kind="acc_failure",
        severity=lambda i, j: "info" if i > 0 else "critical", persistence_s=2.0,
        summary=lambda i, j: "", evidence=lambda i, j: {}, sample_s=1.0,
        span=lambda i, j: (t[i], t[j - 1] + 0.5))
    # the second run lasts one sample (1 s) and does not persist
    assert [(e.severity, e.t_start, e.t_end) for e in ev] == [("critical", 0.0, 1.5)]
    ev = events_from_state(
        t, np.array([1, 1, 0, 0, 1, 0], dtype=bool), kind="acc_failure",
        severity=lambda i, j: "info" if i > 0 else "critical", persistence_s=0.0,
        summary=lambda i, j: "", evidence=lambda i, j: {})
    assert [e.severity for e in ev] == ["critical", "info"]


def test_point_events_are_never_merged():
    from sdanc_ground.ground.events import point_events

    ev = point_events(np.array([2.0, 2.0, 3.0]), kind="sequence_jump", severity="warning",
                      summary=lambda k: f"#{k}", evidence=lambda k: {"k": k})
    assert [(e.t_start, e.t_end, e.summary) for e in ev] == [(2.0, 2.0, "#0"), (2.0, 2.0, "#1"),
                                                             (3.0, 3.0, "#2")]
