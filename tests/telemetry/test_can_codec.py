"""The DBC-driven CAN codec: exact round trips, the grid, and the assembler's damage reports."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import telemetry_schemas as ts
from sdanc_ground.telemetry.can_assembler import CanFrameAssembler, decode_frames
from sdanc_ground.telemetry.can_codec import EncodeError, default_codec
from sdanc_ground.telemetry.contract import on_grid
from sdanc_ground.telemetry.frames import AccSample, Housekeeping, SunPulse
from sdanc_ground.telemetry.report import DecodeReport

from .test_can_strategies import any_frame, frame_lists


@settings(max_examples=400, deadline=None)
@given(any_frame)
def test_round_trip_every_kind(frame) -> None:
    codec = default_codec()
    messages = codec.encode(frame)
    assert decode_frames(codec, messages) == [frame]
    for fid, data in messages:
        spec = codec.by_id[fid]
        assert len(data) == spec.length and spec.kind == frame.KIND


@settings(max_examples=100, deadline=None)
@given(frame_lists)
def test_round_trip_streams(frames) -> None:
    codec = default_codec()
    messages = [m for f in frames for m in codec.encode(f)]
    assert decode_frames(codec, messages) == frames


@settings(max_examples=200, deadline=None)
@given(any_frame)
def test_encoding_is_cantools(frame) -> None:
    """Every message is what cantools encodes from the signal values (no second layout)."""
    codec = default_codec()
    db = ts.load_dbc()
    for fid, data in codec.encode(frame):
        spec = codec.by_id[fid]
        values = codec.signal_values(frame, spec)
        assert db.get_message_by_frame_id(fid).encode(values, strict=True) == data


def test_on_grid_rounds_saturates_and_wraps() -> None:
    hk = Housekeeping(1000, 6.283185307, 0.2, 1.234567891, -3.0, 1e-7, 17.4321, 2, 70000, 65537)
    g = on_grid(hk)
    assert g.spin_rate_hat == pytest.approx(6.28319, abs=1e-12)
    assert g.alpha_z_hat == pytest.approx(0.0655355)  # saturated at the top of the range
    assert g.omega_y_hat == pytest.approx(-2.62144)
    assert g.misalignment_hat == 0.0
    assert g.zcd_count == 70000 % 65536 and g.sun_count == 1
    assert on_grid(g) == g
    assert decode_frames(default_codec(), default_codec().encode(g)) == [g]
    assert abs(g.deadband_mrad - 17.45) < 1e-9


def test_on_grid_leaves_integer_kinds_alone() -> None:
    frame = AccSample(5, 123456, 1000, 3, True, False)
    assert on_grid(frame) == frame


def test_out_of_range_frames_do_not_encode() -> None:
    with pytest.raises(EncodeError):
        default_codec().encode(AccSample(5, 2**32, 0, 0, True, True))
    with pytest.raises(EncodeError):
        default_codec().encode(SunPulse(5, 2**22))


def _feed(messages):
    report = DecodeReport("mem", "can")
    asm = CanFrameAssembler(default_codec(), report)
    for i, (fid, data) in enumerate(messages):
        asm.feed(fid, data, f"message {i}", i)
    asm.finish()
    return asm, report


def _hk(sclk: int) -> Housekeeping:
    return on_grid(Housekeeping(sclk, 6.0, 0.0, 0.1, -0.1, 0.001, 17.5, 2, 1, 2))


def test_unknown_id_and_wrong_length_are_reported() -> None:
    codec = default_codec()
    acc = AccSample(1, 1050, 3, 4, True, True)
    (fid, data), = codec.encode(acc)
    asm, report = _feed([(0x7FF, b"\x00"), (fid, data[:5]), (fid, data)])
    assert asm.frames == [acc]
    assert [i.kind for i in report.issues] == ["unknown_id", "wrong_length"]
    assert report.issues[0].where == "message 0" and report.frames_lost == 2


def test_lost_part_of_a_multi_message_frame() -> None:
    codec = default_codec()
    a, b = codec.encode(_hk(1000)), codec.encode(_hk(1050))
    asm, report = _feed([a[0], a[2], *b])  # part B of the first frame lost
    assert asm.frames == [_hk(1050)]
    kinds = [i.kind for i in report.issues]
    assert kinds == ["incomplete", "incomplete"]
    assert report.frames_lost == 2  # the orphaned part A and part C


def test_parts_with_mismatched_keys_are_not_merged() -> None:
    codec = default_codec()
    a, b = codec.encode(_hk(1000)), codec.encode(_hk(1050))
    asm, report = _feed([a[0], b[1], a[2]])
    assert asm.frames == []
    assert report.frames_lost == 3


def test_interleaved_kinds_still_assemble() -> None:
    codec = default_codec()
    hk = codec.encode(_hk(1000))
    acc = AccSample(1, 1000, 3, 4, True, True)
    asm, report = _feed([hk[0], *codec.encode(acc), hk[1], hk[2]])
    assert asm.frames == [acc, _hk(1000)] and not report.issues


def test_stream_ending_inside_a_frame() -> None:
    codec = default_codec()
    asm, report = _feed(codec.encode(_hk(1000))[:2])
    assert asm.frames == [] and report.issues[0].kind == "incomplete"
    assert report.frames_lost == 2


def test_version_message() -> None:
    codec = default_codec()
    asm, report = _feed([codec.encode_version()])
    assert asm.version_seen and report.schema_version == ts.SCHEMA_VERSION


def test_frames_are_frozen_records() -> None:
    frame = AccSample(1, 2, 3, 4, True, False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        frame.seq = 5  # type: ignore[misc]


@settings(max_examples=300, deadline=None)
@given(
    spin=st.floats(-1.0, 25.0), alpha=st.floats(-0.1, 0.1), wx=st.floats(-3.0, 3.0),
    wy=st.floats(-3.0, 3.0), mis=st.floats(-0.1, 0.1), db=st.floats(0.0, 900.0),
    mode=st.integers(0, 15), zcd=st.integers(0, 200000), sun=st.integers(0, 200000),
)
def test_on_grid_is_the_cantools_round_trip(spin, alpha, wx, wy, mis, db, mode, zcd, sun):
    """contract.on_grid equals what cantools encodes and decodes, bit for bit."""
    frame = on_grid(Housekeeping(1_000_050, spin, alpha, wx, wy, mis, db, mode, zcd, sun))
    db_ = ts.load_dbc()
    signals: dict = {}
    for fid, data in default_codec().encode(frame):
        signals.update(db_.get_message_by_frame_id(fid).decode(data))
    assert default_codec().assemble("housekeeping", signals) == frame
