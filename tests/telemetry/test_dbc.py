"""The DBC is the single source of the CAN layout: classic CAN, resolutions as promised, and the
codec's generated decoders agree with cantools on every message."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import telemetry_schemas as ts
from sdanc_ground.telemetry.can_codec import CanCodec, default_codec
from sdanc_ground.telemetry.frames import FRAME_BY_KIND


def _signal(name: str, message: str):
    return ts.load_dbc().get_message_by_name(message).get_signal_by_name(name)


def test_loads_strictly_and_carries_the_schema_version() -> None:
    db = ts.load_dbc()
    assert ts.dbc_schema_version() == ts.SCHEMA_VERSION
    assert db.messages
    assert ts.DBC_PATH.is_file()
    assert ts.schema_path("acc_sample").name == "acc_sample.schema.json"


def test_classic_can_only() -> None:
    for m in ts.load_dbc().messages:
        assert not m.is_extended_frame and m.frame_id < 0x800 and m.length <= 8
        used = sum(s.length for s in m.signals)
        assert used <= 8 * m.length, m.name
        bits = set()
        for s in m.signals:
            assert s.byte_order == "little_endian"
            span = set(range(s.start, s.start + s.length))
            assert not bits & span, f"{m.name}.{s.name} overlaps"
            assert max(span) < 8 * m.length
            bits |= span


def test_every_frame_field_is_carried_once() -> None:
    codec = default_codec()
    for kind, cls in FRAME_BY_KIND.items():
        fields = [f.name for f in dataclasses.fields(cls)]
        assert ts.kind_fields(kind) and set(ts.kind_fields(kind)) == set(fields)
        values = [s.name for m in codec.by_kind[kind] for s in m.signals if s.role == "value"]
        assert len(values) == len(set(values)), kind


def test_acc_sample_layout() -> None:
    m = ts.load_dbc().get_message_by_name("AccSample")
    lengths = {s.name: s.length for s in m.signals}
    assert lengths == {"seq": 8, "sclk_ms": 32, "acc1": 10, "acc2": 10, "healthy1": 1,
                       "healthy2": 1}
    assert m.length == 8


@pytest.mark.parametrize(("name", "message", "lo", "hi", "res"), [
    ("omega_x_hat", "HousekeepingB", -2.0, 2.0, 1e-5),
    ("omega_y_hat", "HousekeepingB", -2.0, 2.0, 1e-5),
    ("spin_rate_hat", "HousekeepingC", 0.0, 15.0, 1e-5),
    ("alpha_z_hat", "HousekeepingB", -0.05, 0.05, 1e-6),
    ("misalignment_hat", "HousekeepingC", -0.05, 0.05, 1e-6),
    ("deadband_mrad", "HousekeepingC", 0.0, 600.0, 0.1),
])
def test_housekeeping_range_and_resolution(name, message, lo, hi, res) -> None:
    s = _signal(name, message)
    assert s.scale <= res
    raw_lo = -(1 << (s.length - 1)) if s.is_signed else 0
    raw_hi = (1 << (s.length - 1)) - 1 if s.is_signed else (1 << s.length) - 1
    assert raw_lo * s.scale + s.offset <= lo and raw_hi * s.scale + s.offset >= hi
    assert s.minimum <= lo and s.maximum >= hi
    assert s.unit and s.comment


def test_split_fields_cover_their_ranges() -> None:
    assert _signal("edge_us__ms", "SunPulse").scale == 1000
    assert _signal("edge_us__us", "SunPulse").maximum == 999
    assert _signal("utc_ns__s", "ClockCorrelationA").scale == 1_000_000_000
    assert _signal("utc_ns__ns", "ClockCorrelationB").maximum == 999_999_999
    assert _signal("width_us", "SunPulse").length == 22


def test_codec_rejects_a_layout_that_misses_a_field() -> None:
    import cantools

    text = ts.dbc_text().replace(" SG_ acc2 : 50|10@1+ (1,0) [0|1023] \"count\" GROUND\n", "")
    db = cantools.database.load_string(text, database_format="dbc", strict=True)
    with pytest.raises(ValueError, match="acc_sample"):
        CanCodec(db)


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_generated_decoders_equal_cantools(data) -> None:
    codec = default_codec()
    fid = data.draw(st.sampled_from(sorted(codec.by_id)))
    spec = codec.by_id[fid]
    payload = data.draw(st.binary(min_size=spec.length, max_size=spec.length))
    ref = ts.load_dbc().get_message_by_frame_id(fid).decode(payload, decode_choices=False,
                                                            scaling=True)
    ours = codec.decode_signals(fid, payload)
    assert ours == ref
    assert all(type(ours[k]) is type(ref[k]) for k in ref)
