"""ACC READ: unwrapping, the differenced V, single-accelerometer fall-back."""

import math

import pytest

from sdanc_ground.params import ControllerParams
from sdanc_ground.sdanc import acc_read as ar
from sdanc_ground.sdanc.acc_read import AccRead

P = ControllerParams()
RES = P.acc_resolution_mps
KM = P.inertia.km(1.0)
DV_MS = 10.0 / 3500.0 * 1e-3


def make():
    return AccRead(10, RES, DV_MS, KM, -0.012)


def feed(acc, seq, healthy=(True, True), fired=0):
    out = []
    for r in seq:
        out.append(acc.step(r, healthy, fired, 0.0, 0.0))
    return out


def test_unwrap_across_the_counter_wrap():
    acc = make()
    # accelerometer 1 counts up through 1023 -> 0, accelerometer 2 down through 0 -> 1023
    c1 = [1000 + 7 * i for i in range(10)]
    c2 = [20 - 7 * i for i in range(10)]
    raw = [(a & 1023, b & 1023) for a, b in zip(c1, c2, strict=True)]
    v = feed(acc, raw)
    for i, vi in enumerate(v):
        assert vi == pytest.approx(0.5 * (7 * i + 7 * i) * RES, abs=1e-12)
    assert acc.count == [63, -63]
    assert acc.source == ar.SOURCE_BOTH


def test_big_steps_below_half_range_unwrap():
    acc = make()
    feed(acc, [(0, 0), (500, (-500) & 1023), (1000, (-1000) & 1023)])
    assert acc.count == [1000, -1000]


def test_difference_cancels_common_mode():
    acc = make()
    v = feed(acc, [(100, 200), (110, 190), (125, 180)])
    assert v[-1] == pytest.approx(0.5 * (25 + 20) * RES)
    acc2 = make()
    v2 = feed(acc2, [(100, 200), (130, 230)])  # pure common mode
    assert v2[-1] == 0.0


def test_fall_back_on_health_flag_is_continuous():
    acc = make()
    seq = [(i * 3 & 1023, (-i * 3) & 1023) for i in range(20)]
    v = feed(acc, seq[:10])
    v_after = acc.step(seq[10], (True, False), 0, 0.0, 0.0)
    assert acc.source == ar.SOURCE_ACC1
    assert v_after == pytest.approx(v[-1] + 3 * RES)
    # accelerometer 2 failed: its counts no longer matter
    v2 = acc.step((seq[11][0], 777), (True, True), 0, 0.0, 0.0)
    assert v2 == pytest.approx(33 * RES)
    assert acc.source == ar.SOURCE_ACC1  # latched


def test_flag_on_accelerometer_1_uses_minus_v2():
    acc = make()
    feed(acc, [(0, 0), (5, 1019)], healthy=(False, True))
    assert acc.source == ar.SOURCE_ACC2
    assert acc.step((99, 1013), (False, True), 0, 0.0, 0.0) == pytest.approx(11 * RES)


def test_both_flagged_means_no_source():
    acc = make()
    feed(acc, [(0, 0), (1, 1)], healthy=(False, False))
    assert acc.source == ar.SOURCE_NONE


def test_single_accelerometer_subtracts_the_axial_acceleration():
    acc = make()
    acc.step((0, 0), (True, False), 0, 0.0, 0.0)
    # a 50 ms firing gives -dv on the accelerometer; nothing else moves
    dv = DV_MS * 50
    counts = -dv / RES
    raw = math.floor(counts) & 1023
    v = acc.step((raw, 0), (True, False), 50, 0.0, 0.0)
    assert abs(v) <= RES  # only the quantization remains
    assert acc.axial_integral() == pytest.approx(-dv)


def test_frozen_accumulator_is_dropped():
    acc = make()
    seq = [((3 * i) & 1023, (-3 * i) & 1023) for i in range(10)]
    feed(acc, seq)
    assert acc.source == ar.SOURCE_BOTH
    frozen = seq[-1][1]
    for i in range(10, 20):
        acc.step(((3 * i) & 1023, frozen), (True, True), 0, 0.0, 0.0)
    assert acc.source == ar.SOURCE_ACC1
    assert "frozen" in acc.reason


def test_healthy_slow_motion_is_not_frozen():
    acc = make()
    # low spin: each accumulator ticks once in a while, in opposite directions
    c1 = c2 = 0
    for i in range(2000):
        if i % 37 == 0:
            c1 += 1
        if i % 41 == 0:
            c2 -= 1
        acc.step((c1 & 1023, c2 & 1023), (True, True), 0, 0.0, 0.0)
    assert acc.source == ar.SOURCE_BOTH


def test_bias_on_one_accelerometer_is_found_and_blamed():
    acc = make()
    c1 = c2 = 0.0
    for i in range(200):
        # differential signal (oscillation) plus a 0.05 m/s^2 bias on accelerometer 2 after 2 s
        s = 40.0 * math.sin(0.3 * i)
        b = (0.05 * 0.05 / RES) * max(0, i - 40)
        c1, c2 = s, -s + b
        acc.step((math.floor(c1) & 1023, math.floor(c2) & 1023), (True, True), 0,
                 40.0 * math.sin(0.3 * i) * RES / KM, 0.0)
    assert acc.source == ar.SOURCE_ACC1
    assert "disagrees" in acc.reason


def test_common_mode_of_firing_is_not_a_disagreement():
    acc = make()
    total = 0
    for i in range(400):
        total += 50
        cm = -DV_MS * total / RES
        s = 30.0 * math.sin(0.2 * i)
        acc.step((math.floor(s + cm) & 1023, math.floor(-s + cm) & 1023), (True, True), 50,
                 s * RES / KM, 0.0)
    assert acc.source == ar.SOURCE_BOTH
