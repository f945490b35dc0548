"""Synthetic inputs for the SDANC tests: a small rigid-body plant written here, not plant/.

Scalar RK4 of Euler's equations with the two accelerometers of eq. 1 (at +-r_y, sensing
(0, m, sqrt(1 - m^2)), integrated, quantized and wrapped) and a sun sensor idealised as a pulse
each time the spin angle passes a multiple of 2 pi (small nutation). Axial thrusters: +-M_y and
a_z = -F/mass while on; spin thrusters: -M_z. Test-only; the real simulator is plant/.
"""

from __future__ import annotations

import importlib.machinery
import math
from dataclasses import dataclass, field

from sdanc_ground.params import RPM
from sdanc_ground.sdanc import controller as sdanc_controller
from sdanc_ground.sdanc.interfaces import CycleInput, CycleOutput, SunPulseEdge


@dataclass
class Truth:
    t: list = field(default_factory=list)
    wx: list = field(default_factory=list)
    wy: list = field(default_factory=list)
    wz: list = field(default_factory=list)


class Plant:
    def __init__(self, spin_rpm=50.0, nutation_deg=3.0, phase_deg=0.0, ix=4980.0, iy=5020.0,
                 iz=3000.0, r_y=1.0, m=0.012, res=0.002, bits=10, axial_torque=40.0,
                 axial_thrust=20.0, mass=3500.0, spin_torque=27.0, cycle_ms=50, sclk0=1_000_000,
                 sun_from_s=math.inf, raw0=(517, 3), h=0.005):
        self.ix, self.iy, self.iz = ix, iy, iz
        wz = spin_rpm * RPM
        it = 0.5 * (ix + iy)
        wt = math.tan(math.radians(nutation_deg)) * iz * wz / it
        ph = math.radians(phase_deg)
        # body-frame free nutation: Ix wx^2 ... choose wx = wt cos, wy scaled for Ix != Iy
        self.w = [wt * math.cos(ph), wt * math.sin(ph), wz]
        self.ry, self.m, self.n = r_y, m, math.sqrt(1.0 - m * m)
        self.res, self.mask = res, (1 << bits) - 1
        self.axial_torque, self.a_axial = axial_torque, axial_thrust / mass
        self.spin_torque = spin_torque
        self.cycle_ms = cycle_ms
        self.sclk = sclk0
        self.sun_from = sun_from_s
        self.v = [raw0[0] * res, raw0[1] * res]
        self.phi = 0.0
        self.t = 0.0
        self.h = h
        self.truth = Truth()
        self.acc_frozen = [None, None]
        self.acc_bias = [0.0, 0.0]
        self.healthy = [True, True]

    def _deriv(self, w, my, mz, az0):
        ix, iy, iz = self.ix, self.iy, self.iz
        wx, wy, wz = w
        dwx = (iy - iz) / ix * wy * wz
        dwy = (iz - ix) / iy * wz * wx + my / iy
        dwz = (ix - iy) / iz * wx * wy + mz / iz
        y = self.ry
        ay = -(wx * wx + wz * wz) * y
        az = dwx * y + wy * wz * y + az0
        dv1 = self.m * ay + self.n * az
        # accelerometer 2 at -r_y
        ay2 = (wx * wx + wz * wz) * y
        az2 = -dwx * y - wy * wz * y + az0
        dv2 = self.m * ay2 + self.n * az2
        return (dwx, dwy, dwz, dv1, dv2, wz)

    def _rk4(self, h, my, mz, az0):
        w = self.w
        s = [w[0], w[1], w[2]]
        k1 = self._deriv(s, my, mz, az0)
        k2 = self._deriv([s[i] + 0.5 * h * k1[i] for i in range(3)], my, mz, az0)
        k3 = self._deriv([s[i] + 0.5 * h * k2[i] for i in range(3)], my, mz, az0)
        k4 = self._deriv([s[i] + h * k3[i] for i in range(3)], my, mz, az0)
        d = [(k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) * h / 6.0 for i in range(6)]
        self.w = [w[0] + d[0], w[1] + d[1], w[2] + d[2]]
        self.v[0] += d[3] + self.acc_bias[0] * h
        self.v[1] += d[4] + self.acc_bias[1] * h
        phi0 = self.phi
        self.phi += d[5]
        self.t += h
        return phi0

    def _segment(self, length, my, mz, az0, pulses):
        if length <= 0.0:
            return
        n = max(1, math.ceil(length / self.h - 1e-9))
        h = length / n
        for _ in range(n):
            phi0 = self._rk4(h, my, mz, az0)
            k0 = math.floor(phi0 / (2 * math.pi))
            k1 = math.floor(self.phi / (2 * math.pi))
            if k1 > k0 and self.t >= self.sun_from:
                frac = (k1 * 2 * math.pi - phi0) / (self.phi - phi0)
                te = self.t - h + frac * h
                width = math.radians(10.0) / max(abs(self.w[2]), 1e-6)
                pulses.append((te, width))

    def read(self, pulses=()) -> CycleInput:
        raw = []
        for i in (0, 1):
            if self.acc_frozen[i] is not None:
                raw.append(self.acc_frozen[i])
            else:
                raw.append(math.floor(self.v[i] / self.res) & self.mask)
        t0 = self.sclk * 1000
        sp = tuple(SunPulseEdge(int(round(t0 - (self.t - te) * 1e6)), int(round(w * 1e6)))
                   for te, w in pulses)
        self.truth.t.append(self.t)
        self.truth.wx.append(self.w[0])
        self.truth.wy.append(self.w[1])
        self.truth.wz.append(self.w[2])
        return CycleInput(self.sclk, (raw[0], raw[1]), (self.healthy[0], self.healthy[1]), sp)

    def advance(self, out: CycleOutput | None):
        """Apply the commands of ``out`` for one cycle; return the sun pulses of the cycle."""
        pulses: list = []
        cyc = self.cycle_ms / 1000.0
        mz = -self.spin_torque if (out is not None and out.spin_thrusters_on) else 0.0
        if out is not None and out.axial_thruster != 0 and out.axial_on_ms > 0:
            on = out.axial_on_ms / 1000.0
            my = out.axial_thruster * self.axial_torque
            self._segment(on, my, mz, -self.a_axial, pulses)
            self._segment(cyc - on, 0.0, mz, 0.0, pulses)
        else:
            self._segment(cyc, 0.0, mz, 0.0, pulses)
        self.sclk += self.cycle_ms
        return pulses


COMPILED = sdanc_controller.__file__.endswith(tuple(importlib.machinery.EXTENSION_SUFFIXES))
"""The SDANC runs as the mypyc build (setup.py), not as its Python source."""


class Recorder:
    """A controller that keeps every input it is stepped with (the compiled Sdanc's methods
    cannot be replaced on an instance)."""

    def __init__(self, controller):
        self.controller = controller
        self.inputs = []

    def step(self, inp, **kw):
        self.inputs.append(inp)
        return self.controller.step(inp, **kw)


def run(controller, plant: Plant, seconds: float, on_cycle=None, debug=None):
    """Closed loop for ``seconds``; returns the list of outputs (and appends each cycle's debug
    record to ``debug`` if given)."""
    outs = []
    pulses: list = []
    n = int(round(seconds * 1000 / plant.cycle_ms))
    for i in range(n):
        inp = plant.read(pulses)
        out, dbg = controller.step(inp)
        outs.append(out)
        if debug is not None:
            debug.append(dbg)
        if on_cycle is not None:
            on_cycle(i, plant, out)
        pulses = plant.advance(out)
    return outs
