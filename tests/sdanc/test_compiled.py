"""The compiled SDANC, plant kernel and smoother passes (setup.py: mypyc) against the same source
run as plain Python, bit for bit.

Two fresh interpreters run the same closed loops and the same ground rerun: one imports the
package as installed (the extension modules beside the sources), the other a copy of the package
without them. Their digests of every output and debug value (``repr`` of floats is exact; arrays
by their bytes) must be equal. The closed loops take in a sensor fault, the sun, a gap in the
clock, the Riccati gains and a what-if tunable; the rerun is the golden pass with resyncs; the
simulations (plant and onboard together) have the sun sensor, the energy sink and an
accelerometer failure; the smoother's passes run on random lists.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import sdanc_ground
from sdanc_ground.sdanc import controller

from .synth import COMPILED

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = Path(sdanc_ground.__file__).resolve().parent

CHILD = r"""
import hashlib, math, sys
sys.path.append(sys.argv[1])  # the repository, for tests.sdanc.synth and the fixtures
from pathlib import Path
from sdanc_ground.params import ControllerParams
from sdanc_ground.sdanc import Sdanc, SdancTunables, controller
from tests.sdanc.synth import Plant, run

digest = hashlib.sha256()

def loop(params, plant, seconds, on_cycle=None, tunables=None):
    dbg = []
    outs = run(Sdanc(params, tunables=tunables), plant, seconds, on_cycle, debug=dbg)
    for out, d in zip(outs, dbg):
        digest.update(repr((out, d)).encode())

def freeze(i, pl, out):  # accelerometer 1 stops counting at 5 s, its health bit still good
    if i == 100:
        pl.acc_frozen[0] = math.floor(pl.v[0] / pl.res) & pl.mask

def clock_gap(i, pl, out):  # the clock jumps by 2 s at 8 s
    if i == 160:
        pl.sclk += 2000

loop(ControllerParams(initial_spin_rpm=50.0), Plant(spin_rpm=40, nutation_deg=30), 40.0)
loop(ControllerParams(), Plant(spin_rpm=70, nutation_deg=8, raw0=(3, 900)), 12.0, freeze)
loop(ControllerParams(), Plant(spin_rpm=10, nutation_deg=3, sun_from_s=5.0), 30.0, clock_gap)
loop(ControllerParams(gain_form="riccati"), Plant(spin_rpm=60, nutation_deg=3), 20.0,
     tunables=SdancTunables(zcd_hysteresis=0.2))

from sdanc_ground.ground.cycles import assemble
from sdanc_ground.ground.replay import replay_parameters
from sdanc_ground.ground.rerun import rerun_segment, resync_state
from sdanc_ground.telemetry.stream import open_stream

path = Path(sys.argv[1]) / "fixtures" / "golden" / "run.mcap"
rec = open_stream(path)
params = replay_parameters(rec, None, ())[0]
cycles = assemble(rec.columns, params.acc_counter_bits, str(path), placement=rec.placement)
resync = tuple(k for k in range(cycles.n // 3, cycles.n, 997) if resync_state(cycles, k))[:3]
table, state = rerun_segment(cycles, params, SdancTunables(), resync, (), 0, cycles.n)
digest.update(table.tobytes())
digest.update(repr(state).encode())
from sdanc_ground.scenario import load_scenario
from sdanc_ground.simulate import simulate

for name, sets in (("nominal", ["duration_s=300"]), ("paper-fig8-9", ["duration_s=60"]),
                   ("acc-failure", ["duration_s=320"])):
    run = simulate(load_scenario(name, sets))
    digest.update(repr((run.truth_rows, run.onboard_rows)).encode())
import numpy as np
from sdanc_ground.ground import smoother_kernel

rng = np.random.default_rng(5)  # the smoother's passes on lists, 5000 cycles, 12 gain rows
n, rows = 5000, 12
ins = [rng.normal(size=n), rng.normal(size=n) * 1e-3, np.cos(rng.normal(size=n)),
       rng.normal(size=n) * 0.1, rng.normal(size=n) * 0.1, rng.normal(size=n) * 1e-3,
       rng.integers(0, rows, n), rng.normal(size=4 * rows) * 0.1,
       rng.normal(size=16 * rows) * 0.1, rng.normal(size=4)]
outs = [[0.0] * (4 * n), [0.0] * (4 * n), [0.0] * (4 * n), [0.0] * n]
smoother_kernel.passes(*(v.tolist() for v in ins), *outs)
digest.update(repr(outs).encode())
from sdanc_ground.plant import kernel
print(controller.__file__, kernel.__file__, smoother_kernel.__file__)
print(digest.hexdigest())
"""


def _child(cwd: Path) -> tuple[tuple[str, ...], str]:
    """(the controller's, the plant kernel's and the smoother kernel's module files, the
    digest) from a fresh interpreter started in ``cwd``."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run([sys.executable, "-c", CHILD, str(ROOT)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    *modules, digest = done.stdout.split()[-4:]
    return tuple(modules), digest


@pytest.mark.slow
def test_compiled_equals_pure_python(tmp_path):
    if not COMPILED:
        pytest.skip("the SDANC is not compiled here (SDANC_PURE_PYTHON=1 install)")
    pure = tmp_path / "pure"
    # the package without its extension modules, first on the child's path (its cwd)
    shutil.copytree(PACKAGE, pure / "sdanc_ground",
                    ignore=shutil.ignore_patterns("*.so", "__pycache__"))
    elsewhere = tmp_path / "installed"
    elsewhere.mkdir()
    compiled_module, compiled_digest = _child(elsewhere)
    pure_module, pure_digest = _child(pure)
    assert all(m.endswith(".so") for m in compiled_module), compiled_module
    assert all(m.endswith(".py") for m in pure_module), pure_module
    assert compiled_digest == pure_digest


def test_the_compiled_modules_are_built_from_the_sources():
    """An extension module older than its ``.py`` runs code that is no longer the source (an
    edit without a rebuild): ``make`` rebuilds (its install stamp depends on the sources)."""
    if not COMPILED:
        pytest.skip("the SDANC is not compiled here (SDANC_PURE_PYTHON=1 install)")
    stale = []
    for source in sorted([*(PACKAGE / "sdanc").glob("*.py"), PACKAGE / "plant" / "kernel.py",
                          PACKAGE / "ground" / "smoother_kernel.py"]):
        built = list(source.parent.glob(source.stem + ".*.so"))
        if built and built[0].stat().st_mtime < source.stat().st_mtime:
            stale.append(source.name)
    assert not stale, f"rebuild (make, or pip install -e .): {', '.join(stale)} changed since"


def test_the_compiled_build_is_the_default():
    """CI and `make` build the compiled SDANC; only an explicit SDANC_PURE_PYTHON=1 install
    does without (setup.py)."""
    if os.environ.get("SDANC_PURE_PYTHON") == "1":
        pytest.skip("SDANC_PURE_PYTHON=1")
    assert COMPILED, f"{controller.__file__} is not an extension module: reinstall (make)"
