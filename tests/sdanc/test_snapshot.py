"""Sdanc.snapshot / Sdanc.restore: a restored controller continues bit for bit (no wire)."""

import math

import numpy as np
import pytest

from sdanc_ground.params import ControllerParams
from sdanc_ground.sdanc import Sdanc, SdancTunables
from sdanc_ground.sdanc import snapshot as snap

from .synth import Plant, Recorder, run


def _inputs(params, plant, seconds, on_cycle=None):
    recorder = Recorder(Sdanc(params))
    run(recorder, plant, seconds, on_cycle)
    return recorder.inputs


def _foreign():
    def cb(i, pl, out):
        if i == 100:
            pl.acc_frozen[0] = math.floor(pl.v[0] / pl.res) & pl.mask

    return _inputs(ControllerParams(), Plant(spin_rpm=70, nutation_deg=8, raw0=(3, 900)), 12.0,
                   cb)


_FOREIGN = _foreign()


def _continues(params, inputs, ks, sclk_shift_ms=0):
    """Snapshot a reference run at each k of ``ks``; restore into a controller that ran on
    something else; every output and debug record from k + 1 on must be identical."""
    ref = Sdanc(params)
    outs, snaps = [], {}
    for k, inp in enumerate(inputs):
        outs.append(ref.step(inp))
        if k in ks:
            snaps[k] = ref.snapshot()
    for k, values in snaps.items():
        assert all(isinstance(v, float) for v in values)
        other = Sdanc(params)
        for inp in _FOREIGN:  # another pass's history (one accelerometer frozen), then restore
            other.step(inp)
        shifted = [type(i)(i.sclk_ms + sclk_shift_ms, i.acc_raw, i.acc_healthy,
                           tuple(type(p)(p.edge_us + 1000 * sclk_shift_ms, p.width_us)
                                 for p in i.sun_pulses)) for i in inputs]
        other.restore(values, shifted[k].sclk_ms)
        assert other.output() == outs[k][0]
        assert other.snapshot()[1:] == values[1:]
        got = [other.step(inp) for inp in shifted[k + 1:]]
        assert got == outs[k + 1:], f"restore at cycle {k} diverged"


def test_restore_continues_bit_identical_zcd_sun_and_spin_down():
    params = ControllerParams(initial_spin_rpm=30.0)
    inputs = _inputs(params, Plant(spin_rpm=30, nutation_deg=3, sun_from_s=30.0), 80.0)
    _continues(params, inputs, {0, 1, 150, 333, 700, 1201})


def test_restore_on_another_clock_is_exact():
    """The ground reruns on its continuous clock: the origin comes from the clock given."""
    params = ControllerParams(initial_spin_rpm=30.0)
    inputs = _inputs(params, Plant(spin_rpm=30, nutation_deg=3, sun_from_s=20.0), 40.0)
    _continues(params, inputs, {401, 650}, sclk_shift_ms=-2_000)


def test_restore_after_an_accelerometer_fault_is_exact():
    params = ControllerParams(initial_spin_rpm=60.0)

    def cb(i, pl, out):
        if i == 400:
            pl.acc_frozen[1] = math.floor(pl.v[1] / pl.res) & pl.mask

    inputs = _inputs(params, Plant(spin_rpm=60, nutation_deg=3), 40.0, cb)
    _continues(params, inputs, {390, 405, 500})


def test_snapshot_length_and_damage_are_checked():
    params = ControllerParams()
    c = Sdanc(params)
    with pytest.raises(ValueError, match="stepped"):
        c.snapshot()
    inputs = _inputs(params, Plant(spin_rpm=50, nutation_deg=3), 2.0)
    for inp in inputs:
        c.step(inp)
    values = c.snapshot()
    assert len(values) == snap.snapshot_length(SdancTunables().acc_disagree_window)
    assert values[0] == len(values)
    other = Sdanc(params, SdancTunables(acc_disagree_window=10))
    with pytest.raises(ValueError, match="doubles"):
        other.restore(values, inputs[-1].sclk_ms)
    damaged = list(values)
    damaged[snap.HEADER] = math.nan  # t_prev
    with pytest.raises(ValueError, match="t_prev"):
        Sdanc(params).restore(damaged, inputs[-1].sclk_ms)
    # an elapsed clock that disagrees with t_prev would make the next step integrate over years
    # (a hostile recording's snapshot: the replay hung); an infinite count is no integer
    damaged = list(values)
    damaged[1] = 1e9
    with pytest.raises(ValueError, match="disagree"):
        Sdanc(params).restore(damaged, inputs[-1].sclk_ms)
    offsets = np.cumsum([snap.HEADER] + [codec[0] for _, _, codec in snap.LAYOUT])
    first_int = next(int(at) for at, (_, _, codec) in zip(offsets, snap.LAYOUT, strict=False)
                     if codec is snap._INT)
    for bad in (math.inf, -math.inf):
        damaged = list(values)
        damaged[first_int] = bad
        with pytest.raises(ValueError, match="integer"):
            Sdanc(params).restore(damaged, inputs[-1].sclk_ms)
