"""The HTML report: self-contained, input strings escaped, no Python reprs, wraps apart."""

import base64
import re

import numpy as np
import pandas as pd

from sdanc_ground.ground.events import Anomaly
from sdanc_ground.ground.products.report import format_value, write_report


def _rec(n=200):
    t = np.arange(n) * 0.05
    return pd.DataFrame({
        "t": t, "spin_rpm": 60 - t, "best_spin_rpm": 60 - t, "sigma_spin_rpm": 0.01 + 0 * t,
        "onboard_spin_rpm": 60 - t, "nutation_deg": 3 + 0 * t, "best_nutation_deg": 3 + 0 * t,
        "deadband_mrad": 30 + 0 * t, "omega_x": np.sin(t), "best_omega_x": np.sin(t),
        "onboard_omega_x": np.sin(t), "omega_y": np.cos(t), "best_omega_y": np.cos(t),
        "onboard_omega_y": np.cos(t), "axial_on_ms": (np.arange(n) % 10 == 0) * 30,
        "axial_thruster": np.ones(n), "spin_thrusters_on": np.ones(n, dtype=bool),
    })


def _decode(issues):
    counts = {}
    for i in issues:
        counts[i["kind"]] = counts.get(i["kind"], 0) + 1
    return {"format": "mcap", "schema_version": "1.0.0", "frames_kept": 400, "records_lost": 1,
            "samples_missing": 0, "frames_by_kind": {"acc_sample": 200, "housekeeping": 200},
            "issue_counts": counts, "issues": issues}


def _issue(kind, where="frame 3", detail="detail", lost=0):
    return {"kind": kind, "where": where, "detail": detail, "frames_lost": lost, "sclk_ms": None}


def test_metadata_script_is_escaped(tmp_path):
    evil = "<script>alert('x')</script>"
    anomalies = [Anomaly("telemetry_gap", "warning", 1.0, 2.0, f"gap near {evil}", {"w": evil})]
    path = write_report(tmp_path, title=evil, rec=_rec(), anomalies=anomalies,
                        decode=_decode([_issue("garbage", evil, evil, 1)]),
                        metadata={"scenario_name": evil}, summary=[("input", evil)])
    html = path.read_text()
    assert "<script>" not in html
    assert "&lt;script&gt;" in html
    # self-contained: every image is embedded as a PNG data URI and decodes
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', html)
    assert len(images) == 5
    for img in images:
        assert base64.b64decode(img)[:8] == b"\x89PNG\r\n\x1a\n"
    assert not re.search(r'src="(?!data:)', html)
    for name in ("spin_rate", "nutation", "transverse_rates", "thrusters", "anomaly_timeline"):
        assert (tmp_path / f"{name}.png").stat().st_size > 1000


def test_no_python_reprs_and_wraps_are_not_issues(tmp_path):
    evidence = {"cycles": np.int64(95), "max_abs_difference": {"omega_x_hat": 0.149},
                "sclk_ms": [1000, 1050], "ratio": np.float64(1 / 3), "ok": True}
    anomalies = [Anomaly("onboard_ground_mismatch", "info", 1.0, 2.0, "differ", evidence)]
    issues = [_issue("sequence_wrap")] * 70 + [_issue("bad_crc", "chunk 2", "crc mismatch", 12)]
    html = write_report(tmp_path, title="t", rec=_rec(), anomalies=anomalies,
                        decode=_decode(issues), metadata={}, summary=[]).read_text()
    text = re.sub(r'src="data:[^"]+"', "", html)
    for repr_mark in ("{'", "['", "[1000", "np.", "None", "True"):
        assert repr_mark not in text, repr_mark
    assert "max_abs_difference: omega_x_hat 0.149" in text
    assert "sclk_ms: 1000, 1050" in text and "ratio: 0.333333" in text and "ok: yes" in text
    assert "wrapped 70 times: normal operation, not an issue" in text
    assert "sequence_wrap" not in text
    rows = re.findall(r"<tr><td>(\w+)</td><td class=\"n\">(\d+)</td>", text)
    assert ("acc_sample", "200") in rows and ("housekeeping", "200") in rows
    assert ("bad_crc", "1") in rows  # issues by kind: one bad_crc, 12 frames lost
    assert '<td>bad_crc</td><td class="n">1</td>\n<td class="n">12</td>' in text


def test_format_value():
    assert format_value(None) == "none"
    assert format_value(np.float32(0.5)) == "0.5"
    assert format_value({"a": [1, 2.0], "b": {"c": False}}) == "a 1, 2, b c no"
