"""reconstruction.mcap: reads with the mcap library, every message valid, values = the table."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import jsonschema
import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType

from fixtures.regenerate import REPLAY, ROOT
from sdanc_ground.ground.products.ground_channels import CONVERSIONS, LOG_LEVELS
from sdanc_ground.ground.products.reconstruction_mcap import FILE_NAME, cycle_log_times
from sdanc_ground.ground.replay import replay
from sdanc_ground.params import RPM
from sdanc_ground.telemetry.stream import open_stream
from tests.hostile import mcap_build as mb

GROUND = ("/sdanc/ground/rerun", "/sdanc/ground/best", "/sdanc/ground/anomalies")
LAYOUT = Path(__file__).resolve().parents[2] / "docs" / "foxglove-layout.json"


def _read(path: Path):
    """Summary and every (schema, channel, message) of an MCAP, with the mcap library."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = list(reader.iter_messages(log_time_order=False))
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return summary, messages, metadata


@pytest.fixture(scope="module")
def nominal(passes):
    passes.sim("nominal", "nominal")
    result = passes.replay("nominal")
    return result, *_read(result.out_dir / FILE_NAME)


def _table(messages, topic: str) -> pd.DataFrame:
    return pd.DataFrame([json.loads(m.data) for _, c, m in messages if c.topic == topic])


def test_reads_with_its_summary_and_index(nominal):
    result, summary, messages, metadata = nominal
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == len(messages)
    assert summary.chunk_indexes
    topics = {c.topic for c in summary.channels.values()}
    assert set(GROUND) <= topics
    counts = Counter(c.topic for _, c, _ in messages)
    n = len(result.reconstruction)
    assert counts["/sdanc/ground/rerun"] == counts["/sdanc/ground/best"] == n
    assert counts["/sdanc/ground/anomalies"] == len(result.anomalies)
    for kind, frames in result.recording.report.frames_by_kind.items():
        assert counts[f"/sdanc/{kind}"] == frames
    by_id = {cid: c.topic for cid, c in summary.channels.items()}
    stats = {by_id[cid]: k for cid, k in summary.statistics.channel_message_counts.items()}
    assert stats == dict(counts)
    assert metadata["sdanc_ground"]["telemetry"] == "copied from the input"
    assert metadata["sdanc"]["scenario_name"] == "nominal"


def test_every_message_validates_against_its_schema(nominal):
    _, summary, messages, _ = nominal
    validators = {
        sid: jsonschema.Draft7Validator(json.loads(s.data)) for sid, s in summary.schemas.items()
    }
    for validator in validators.values():
        validator.check_schema(validator.schema)
    seen = Counter()
    for schema, channel, message in messages:
        validators[schema.id].validate(json.loads(message.data))
        seen[channel.topic] += 1
    assert all(seen[t] > 0 for t in GROUND[:2])
    assert summary.schemas[next(c.schema_id for c in summary.channels.values()
                                if c.topic == GROUND[2])].name == "foxglove.Log"


def test_ground_values_equal_the_reconstruction_table(nominal):
    result, _, messages, _ = nominal
    rec = result.reconstruction
    rerun = _table(messages, "/sdanc/ground/rerun")
    best = _table(messages, "/sdanc/ground/best")
    for col in ("t", "sclk_ms", "spin_rpm", "omega_x", "omega_y", "nutation_deg", "alpha_z",
                "misalignment", "deadband_mrad", "axial_thruster", "axial_on_ms",
                "spin_thrusters_on", "mode", "filled"):
        assert (rerun[col].to_numpy() == rec[col].to_numpy()).all(), col
    np.testing.assert_array_equal(rerun.spin_rate, rec.spin_rpm * CONVERSIONS["rpm->rad/s"])
    assert CONVERSIONS["rpm->rad/s"] == RPM
    for q in ("spin_rpm", "omega_x", "omega_y", "nutation_deg", "alpha_z", "misalignment"):
        np.testing.assert_array_equal(best[q], rec[f"best_{q}"])
        np.testing.assert_array_equal(best[f"sigma_{q}"], rec[f"sigma_{q}"])
        np.testing.assert_array_equal(best[f"{q}_lo"], rec[f"best_{q}"] - rec[f"sigma_{q}"])
        np.testing.assert_array_equal(best[f"{q}_hi"], rec[f"best_{q}"] + rec[f"sigma_{q}"])
    np.testing.assert_array_equal(best.spin_rate_hi,
                                  (rec.best_spin_rpm + rec.sigma_spin_rpm) * RPM)


def test_telemetry_is_copied_as_it_is(nominal, passes):
    _, _, messages, _ = nominal
    _, original, _ = _read(passes.sims["nominal"] / "telemetry.mcap")

    def key(items):
        return Counter((c.topic, m.log_time, m.publish_time, m.sequence, m.data)
                       for _, c, m in items if not c.topic.startswith("/sdanc/ground/"))

    assert key(messages) == key(original)


def test_cycle_times_are_the_telemetry_receive_times(nominal):
    result, _, messages, _ = nominal
    def times_of(topic):
        return {json.loads(m.data)["sclk_ms"]: m.log_time
                for _, c, m in messages if c.topic == topic}

    acc, hk = times_of("/sdanc/acc_sample"), times_of("/sdanc/housekeeping")
    rerun = [(json.loads(m.data)["sclk_ms"], m.log_time)
             for _, c, m in messages if c.topic == "/sdanc/ground/rerun"]
    assert len(rerun) == len(result.reconstruction)
    assert all(t == min(acc[s], hk[s]) for s, t in rerun)  # the cycle's own telemetry
    times = np.array([t for _, t in rerun])
    assert (np.diff(times) >= 0).all()
    sclk = np.array([s for s, _ in rerun])
    assert np.abs(np.diff(times) - np.diff(sclk) * 1_000_000).max() < 50_000_000  # < 50 ms


def test_cycle_log_times_fill_gaps_from_the_nearest_cycle():
    sclk = np.array([100, 150, 150, 300, 350])  # 200 and 250 missing; 150 twice
    log = np.array([1_000, 60_000_000, 50_000_000, 210_000_000, 260_000_000])
    got = cycle_log_times(np.arange(100, 351, 50), sclk, log)
    want = [1_000, 50_000_000, 100_000_000, 160_000_000, 210_000_000, 260_000_000]
    # 200 takes 150's time + 50 ms; 250 is nearer 300: 300's time - 50 ms
    assert got.tolist() == want
    backwards = cycle_log_times(np.array([100, 150]), np.array([100, 150]),
                                np.array([90_000_000, 20_000_000]))
    assert backwards.tolist() == [90_000_000, 90_000_000]  # made non-decreasing


RE_ENCODED = "re-encoded from the decoded frames"


@pytest.mark.parametrize("name, how", [("golden/run.blf", RE_ENCODED),
                                       ("damaged/bad_crc.mcap", RE_ENCODED),
                                       ("golden/run.mcap", "copied from the input")])
def test_can_and_damaged_inputs_carry_their_decoded_frames(name, how, tmp_path):
    params = REPLAY / "scenario.toml" if name.endswith(".blf") else None
    result = replay(ROOT / name, tmp_path, params_file=params)
    summary, messages, metadata = _read(tmp_path / FILE_NAME)
    assert metadata["sdanc_ground"]["telemetry"] == how
    counts = Counter(c.topic for _, c, _ in messages)
    decoded = open_stream(ROOT / name).report.frames_by_kind
    assert {k: counts[f"/sdanc/{k}"] for k in decoded} == decoded
    assert counts["/sdanc/ground/best"] == len(result.reconstruction)
    validators = {sid: jsonschema.Draft7Validator(json.loads(s.data))
                  for sid, s in summary.schemas.items()}
    anomalies = []
    for schema, channel, message in messages:
        doc = json.loads(message.data)
        validators[schema.id].validate(doc)
        if channel.topic == "/sdanc/ground/anomalies":
            anomalies.append(doc)
            assert doc["timestamp"]["sec"] * 10**9 + doc["timestamp"]["nsec"] == message.log_time
    assert sorted((a["kind"], a["t_start"]) for a in anomalies) == sorted(
        (a.kind, a.t_start) for a in result.anomalies)
    assert all(a["level"] == LOG_LEVELS[a["severity"]] for a in anomalies)


def test_foxglove_layout_names_only_paths_the_file_has(nominal):
    _, summary, _, _ = nominal
    fields = {}
    for channel in summary.channels.values():
        schema = json.loads(summary.schemas[channel.schema_id].data)
        fields[channel.topic] = (summary.schemas[channel.schema_id].name,
                                 set(schema["properties"]))
    layout = json.loads(LAYOUT.read_text())
    plotted = 0
    for panel_id, config in layout["configById"].items():
        for path in config.get("paths", []):
            topic, _, field = path["value"].rpartition(".")
            assert topic in fields and field in fields[topic][1], (panel_id, path["value"])
            plotted += 1
        if panel_id.startswith("Log!"):
            assert fields[config["topicToRender"]][0] == "foxglove.Log"
        if "topicPath" in config:
            assert config["topicPath"] in fields
    assert plotted >= 10
    ids = set()

    def walk(node):
        if isinstance(node, str):
            ids.add(node)
        else:
            walk(node["first"])
            walk(node["second"])

    walk(layout["layout"])
    assert ids == set(layout["configById"])


def test_an_lz4_input_is_copied_as_it_is(tmp_path):
    """Other writers' default chunk compression: the chunks are copied (still lz4), and the
    mcap library reads the input's telemetry from the product."""
    source = tmp_path / "lz4.mcap"
    mb.write_with_library(mb.read_source(ROOT / "golden/run.mcap"), source, chunk_size=4096,
                          compression=CompressionType.LZ4)
    replay(source, tmp_path / "out")
    summary, messages, metadata = _read(tmp_path / "out" / FILE_NAME)
    assert metadata["sdanc_ground"]["telemetry"] == "copied from the input"
    assert "lz4" in {c.compression for c in summary.chunk_indexes}
    _, original, _ = _read(source)
    assert Counter((c.topic, m.log_time, m.data) for _, c, m in messages
                   if not c.topic.startswith("/sdanc/ground/")) == Counter(
        (c.topic, m.log_time, m.data) for _, c, m in original)
