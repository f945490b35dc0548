"""The HTML report: self-contained, input strings escaped, figures with units."""

import base64
import re

import numpy as np
import pandas as pd

from sdanc_ground.ground.events import Anomaly
from sdanc_ground.ground.products.report import write_report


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


def test_metadata_script_is_escaped(tmp_path):
    evil = "<script>alert('x')</script>"
    anomalies = [Anomaly("telemetry_gap", "warning", 1.0, 2.0, f"gap near {evil}", {"w": evil})]
    path = write_report(tmp_path, title=evil, rec=_rec(), anomalies=anomalies,
                        decode={"format": "mcap", "issues": [
                            {"kind": "garbage", "where": evil, "detail": evil, "frames_lost": 1}]},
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
