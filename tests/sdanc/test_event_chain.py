"""The event chains as parts: their operations, and the wire widths the controller restates."""

import math

import pytest

from sdanc_ground.params import RPM
from sdanc_ground.sdanc.controller import MODE_WIRE_MASK
from sdanc_ground.sdanc.event_chain import SunChain, ZcdChain
from sdanc_ground.sdanc.interfaces import COUNTER_MASK
from sdanc_ground.sdanc.sre import Sre
from sdanc_ground.sdanc.tre import Tre
from sdanc_ground.sdanc.tunables import SdancTunables
from telemetry_schemas import load_dbc

TUN = SdancTunables()


def test_zcd_chain_pairs_contiguous_crossings_into_midpoints():
    z = ZcdChain(TUN)
    assert z.push(1.0, True) is None  # no previous crossing
    assert z.push(2.0, True) is None  # the first midpoint (1.5) has nothing to compare with
    iv = z.push(3.0, True)
    assert (iv.mid, iv.prev_mid, iv.last) == (2.5, 1.5, 0.0) and iv.ratio == math.inf
    iv = z.push(4.0, True)
    assert iv.agree and iv.ratio == 0.0 and z.consistent == 1
    assert z.push(5.0, False) is None  # a lost crossing breaks the chain
    assert (z.prev_mid, z.last_interval, z.consistent, z.referenced) == (None, 0.0, 0, False)


def test_zcd_chain_restart_after_a_correction_keeps_the_last_interval():
    z = ZcdChain(TUN)
    for t in (1.0, 2.0, 3.0, 4.0):
        z.push(t, True)
    z.take_reference()
    z.restart_after_correction()
    assert z.prev_time is None and z.prev_mid is None and not z.referenced
    assert z.last_interval == 1.0
    z.restart()
    assert z.last_interval == 0.0


def test_sun_chain_counts_consistent_intervals():
    s = SunChain(TUN)
    om = 30 * RPM
    period = 2 * math.pi / om
    assert [s.observe(k * period, om) for k in range(4)] == [0, 1, 2, 3]
    assert s.observe(3.5 * period, om) == 0  # half a period: not near 2 pi / Omega
    assert len(s.times) == 3
    s.clear_consistency()
    assert s.consistent == 0 and len(s.times) == 3


def test_tre_rescale_drift_scales_x4_only():
    tre = Tre(0.4, -0.4, 0.01)
    tre.reset(0.5, x1=0.1, x2=0.2)
    before = tre.state()
    tre.rescale_drift(1.5)
    assert tre.state() == (*before[:3], pytest.approx(0.015, rel=1e-15))


def test_sre_drop_reference_makes_the_next_event_an_anchor():
    sre = Sre(50 * RPM, 0.0, 0.3, 0.02, 0.009)
    sre.anchor(1.0)
    sre.drop_reference()
    assert not sre.update(1.0 + 2 * math.pi / (40 * RPM), 1.0)  # anchors, corrects nothing
    assert sre.rate(10.0) == 50 * RPM and sre.n_updates == 0


def test_restated_wire_widths_match_the_dbc():
    signals = {s.name: s for m in load_dbc().messages for s in m.signals}
    for name in ("zcd_count", "sun_count"):
        assert (1 << signals[name].length) - 1 == COUNTER_MASK
    assert (1 << signals["mode"].length) - 1 == MODE_WIRE_MASK
