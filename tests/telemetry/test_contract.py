"""The wire contract in code: widths from the DBC, one grid, range checks both ways."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.writer import Writer

import telemetry_schemas as ts
from sdanc_ground.errors import UsageError
from sdanc_ground.telemetry import contract
from sdanc_ground.telemetry.can_assembler import CanFrameAssembler
from sdanc_ground.telemetry.can_codec import EncodeError, default_codec
from sdanc_ground.telemetry.frames import AccSample, ClockCorrelation, Housekeeping, SunPulse
from sdanc_ground.telemetry.mcap_reader import read_mcap
from sdanc_ground.telemetry.report import DecodeReport


def test_widths_come_from_the_dbc() -> None:
    w = contract.wire()
    db = ts.load_dbc()
    acc = db.get_message_by_name("AccSample")
    assert w.seq_modulus == 1 << acc.get_signal_by_name("seq").length == 256
    assert w.acc_counter_bits == acc.get_signal_by_name("acc1").length == 10
    assert w.sclk_wrap_ms == 1 << 32
    assert w.mode_bits == 4
    assert set(w.wrapping) >= {("acc_sample", "seq"), ("acc_sample", "acc1"),
                               ("housekeeping", "zcd_count"), ("housekeeping", "sun_count")}
    assert ("housekeeping", "mode") not in w.wrapping
    assert w.rule("housekeeping", "zcd_count").modulus == 1 << 16


def test_mode_bits_are_the_controllers() -> None:
    from sdanc_ground.sdanc import controller as c

    assert contract.MODE_BIT_MEANINGS.keys() == {c.MODE_SUN, c.MODE_SPIN_ON, c.MODE_SPIN_DONE,
                                                  c.MODE_ACC_DEGRADED}


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-30.0, 30.0), min_size=1, max_size=20))
def test_vectorised_grid_equals_on_grid(values) -> None:
    for field in ("spin_rate_hat", "omega_x_hat", "alpha_z_hat", "deadband_mrad"):
        frames = [contract.on_grid(Housekeeping(**{**_hk_fields(), field: v})) for v in values]
        expected = np.array([getattr(f, field) for f in frames])
        got = contract.grid("housekeeping", field, np.array(values))
        assert np.array_equal(got, expected)
    counts = np.array([0, 65535, 65536, 200001])
    assert contract.grid("housekeeping", "zcd_count", counts).tolist() == [0, 65535, 0, 3393]


def _hk_fields() -> dict:
    return dict(sclk_ms=0, spin_rate_hat=1.0, alpha_z_hat=0.0, omega_x_hat=0.0, omega_y_hat=0.0,
                misalignment_hat=0.0, deadband_mrad=0.0, mode=0, zcd_count=0, sun_count=0)


def test_grid_end_point_is_accepted() -> None:
    """16383 * 0.05 is 819.1500000000001: on the grid, so inside the contract."""
    frame = contract.on_grid(Housekeeping(**{**_hk_fields(), "deadband_mrad": 900.0}))
    assert frame.deadband_mrad > 819.15
    assert contract.violation(frame) is None
    default_codec().encode(frame)


def test_sensor_config_check() -> None:
    contract.check_sensor_config(10)
    contract.check_sensor_config(8, [(1, 1)])
    with pytest.raises(UsageError, match="acc_counter_bits = 12.*1023"):
        contract.check_sensor_config(12)
    with pytest.raises(UsageError, match="stuck"):
        contract.check_sensor_config(10, [(1 << 12, 1 << 12)])


def test_can_writer_refuses_out_of_range_with_one_line() -> None:
    with pytest.raises(EncodeError) as info:
        default_codec().encode(AccSample(1, 2, 4000, 0, True, True))
    assert str(info.value) == ("acc_sample.acc1 = 4000 is outside the wire contract "
                               "(integer 0..1023)")


def test_receive_times_one_function_for_both_writers() -> None:
    frames = [ClockCorrelation(1000, 10**18), SunPulse(1_500_250, 10), AccSample(0, 2000, 0, 0,
                                                                                 True, True)]
    can_t = contract.receive_times_ns(frames, latency_ns=2_000_000, edge_ms=True)
    mcap_t = contract.receive_times_ns(frames, latency_ns=0, edge_ms=False)
    assert can_t[1] == 10**18 + 500 * 1_000_000 + 2_000_000
    assert mcap_t[1] == 10**18 + 500_250_000
    assert mcap_t[2] == 10**18 + 1000 * 1_000_000
    # across an SCLK wrap the nearest SCLK is meant
    wrap = contract.wire().sclk_wrap_ms
    wrapped = contract.receive_times_ns([ClockCorrelation(wrap - 10, 10**18),
                                         AccSample(0, 40, 0, 0, True, True)],
                                        latency_ns=0, edge_ms=False)
    assert wrapped[1] == 10**18 + 50 * 1_000_000


def _can_feed(messages):
    report = DecodeReport("mem", "can")
    asm = CanFrameAssembler(default_codec(), report)
    for i, (fid, data) in enumerate(messages):
        asm.feed(fid, data, f"message {i}", i)
    asm.finish()
    return asm, report


def test_can_reader_reports_out_of_range_values() -> None:
    codec = default_codec()
    ((fid, data),) = codec.encode(SunPulse(5_000_123, 10))
    raw = int.from_bytes(data, "little")
    raw |= 0x3FF << 32  # edge_us__us = 1023 > 999
    bad = raw.to_bytes(8, "little")
    asm, report = _can_feed([(fid, data), (fid, bad)])
    assert asm.frames == [SunPulse(5_000_123, 10)]
    assert report.counts() == {"out_of_range": 1}
    assert report.issues[0].frames_lost == 1 and "edge_us__us = 1023" in report.issues[0].detail
    # the second part of a clock correlation: utc_ns__ns above 999999999
    parts = codec.encode(ClockCorrelation(7, 10**18 + 5))
    fid_b, data_b = parts[1]
    raw_b = int.from_bytes(data_b, "little") | (0x3FFFFFFF << 32)
    asm, report = _can_feed([parts[0], (fid_b, raw_b.to_bytes(8, "little")), *parts])
    assert asm.frames == [ClockCorrelation(7, 10**18 + 5)]
    assert report.counts() == {"out_of_range": 1, "incomplete": 1}


def _mcap_with(tmp_path, kind: str, texts: list[bytes]):
    path = tmp_path / f"{kind}.mcap"
    with open(path, "wb") as fh:
        writer = Writer(fh)
        writer.start()
        schema = writer.register_schema(f"sdanc.{kind}", "jsonschema",
                                        ts.schema_path(kind).read_bytes())
        channel = writer.register_channel(f"/sdanc/{kind}", "json", schema)
        for i, text in enumerate(texts):
            writer.add_message(channel, log_time=i, data=text, publish_time=i)
        writer.finish()
    return path


GOOD = {"seq": 1, "sclk_ms": 50, "acc1": 3, "acc2": 4, "healthy1": True, "healthy2": True}


@pytest.mark.parametrize("field, text", [
    ("acc1", b"4000"), ("acc1", b"1180591620717411303424"), ("seq", b"-1"),
    ("sclk_ms", b"4294967296"),
])
def test_mcap_reader_reports_out_of_range_integers(tmp_path, field, text) -> None:
    good = json.dumps(GOOD).encode()
    bad = good.replace(f'"{field}": {GOOD[field]}'.encode(), f'"{field}": '.encode() + text)
    assert bad != good
    rec = read_mcap(_mcap_with(tmp_path, "acc_sample", [good, bad, good]))
    assert len(rec.frames) == 2
    assert rec.report.counts() == {"out_of_range": 1}
    assert rec.report.issues[0].frames_lost == 1


@pytest.mark.parametrize("value", [b"NaN", b"Infinity", b"-Infinity", b"1e400", b"25.0",
                                   b"1" + b"0" * 400])
def test_mcap_reader_reports_non_finite_and_absurd_floats(tmp_path, value) -> None:
    fields = {**_hk_fields(), "spin_rate_hat": 1.5}
    good = json.dumps(fields).encode()
    bad = good.replace(b'"spin_rate_hat": 1.5', b'"spin_rate_hat": ' + value)
    rec = read_mcap(_mcap_with(tmp_path, "housekeeping", [good, bad]))
    assert len(rec.frames) == 1
    assert rec.report.counts() == {"out_of_range": 1}


def test_mcap_reader_refuses_deep_nesting_as_damage(tmp_path) -> None:
    good = json.dumps(GOOD).encode()
    deep = b'{"seq": ' + b"[" * 100_000 + b"]" * 100_000 + b"}"
    rec = read_mcap(_mcap_with(tmp_path, "acc_sample", [good, deep, good]))
    assert len(rec.frames) == 2
    (issue,) = rec.report.issues
    assert issue.kind == "garbage" and "nested too deeply" in issue.detail
