"""Truth stays in the plant (DESIGN.md principle 3): a recording of a fault scenario with
dispersions carries none of the truth, and what the ground writes cannot show it either.

The scenario's true values are chosen with many significant digits so that an estimate printed
to a few decimals cannot match them by chance; each is looked for as TOML, repr and short
formatting would write it, in the raw bytes of every format and in the decompressed MCAP records.
"""

from __future__ import annotations

import tomllib

import pytest
from mcap.stream_reader import StreamReader

from sdanc_ground.ground.replay import replay
from sdanc_ground.scenario import ONBOARD_LOAD_KEY, load_scenario
from sdanc_ground.simulate import save_run, simulate
from sdanc_ground.telemetry.stream import FORMATS, open_stream

SEED = 987654321
TRUE = {
    "spacecraft.ix_kgm2": 5123.4375, "spacecraft.iy_kgm2": 5234.8125,
    "spacecraft.iz_kgm2": 3123.5625, "initial.nutation_deg": 3.4140625,
    "initial.nutation_phase_deg": 17.3828125, "dissipation.power_w": 1.4384765625,
}
FAULT = {"kind": "acc_bias", "accelerometer": 1, "t_s": 7.62890625,
         "bias_mps2": 0.037353515625, "flagged": False}
DISPERSION = {"dispersion.spin_rate_frac": 0.05, "dispersion.misalignment_max_mrad": 3.0,
              "dispersion.cm_offset_max_m": 0.01, "dispersion.thrust_frac": 0.05}
WORDS = (b"acc_bias", b"bias_mps2", b"[[faults]]", b"faults", b"[dispersion]", b"spin_rate_frac",
         b"[spacecraft]", b"[initial]", b"[dissipation]", b"power_w", b"nutation_deg", b"seed")
"""Names that only the truth carries (section headers, fault kind and keys)."""
FAULT_WORDS = (b"acc_bias", b"bias_mps2")
"""The fault's names: the ground products may say "nutation_deg" of their own estimates."""


def _overrides() -> list[str]:
    fault = ", ".join(f"{k} = {str(v).lower() if isinstance(v, bool) else repr(v)}"
                      for k, v in FAULT.items())
    return ([f"{k}={v!r}" for k, v in {**TRUE, **DISPERSION}.items()]
            + ["name=\"isolation-case\"", "duration_s=20", "sun.eclipse_exit_s=5",
               f"faults=[{{{fault}}}]"])


def _forms(value) -> set[bytes]:
    """How a value would appear written out: repr, TOML, and 6 to 10 significant digits."""
    if isinstance(value, int):
        return {str(value).encode()}
    out = {repr(value)} | {f"{value:.{n}g}" for n in range(6, 11)}
    return {s.encode() for s in out if len(s.lstrip("-").replace(".", "")) >= 5}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    sc = load_scenario("torque-free", _overrides(), seed=SEED)
    out = tmp_path_factory.mktemp("isolation")
    save_run(simulate(sc), out, tuple(FORMATS))
    return sc, out


def _needles(sc, words=WORDS) -> dict[bytes, str]:
    """Every form of every true value, and the ``words``, with what each is."""
    data = sc.data
    values = {**TRUE, "faults[0].t_s": FAULT["t_s"], "faults[0].bias_mps2": FAULT["bias_mps2"],
              "seed": SEED}
    drawn = {  # the dispersion draws, as resolved into the scenario
        "initial.spin_rpm": data["initial"]["spin_rpm"],
        "sensors.acc_misalignment_mrad": data["sensors"]["acc_misalignment_mrad"],
        "sensors.acc_misalignment_rad": data["sensors"]["acc_misalignment_mrad"] * 1e-3,
        **{f"spacecraft.cm_offset_m[{i}]": v
           for i, v in enumerate(data["spacecraft"]["cm_offset_m"])},
        **{f"actuators.spin_thrust_error[{i}]": v
           for i, v in enumerate(data["actuators"]["spin_thrust_error"])},
        **{f"actuators.axial_thrust_error[{i}]": v
           for i, v in enumerate(data["actuators"]["axial_thrust_error"])},
    }
    needles = {form: name for name, v in {**values, **drawn}.items() for form in _forms(v)}
    needles.update({w: w.decode() for w in words})
    return needles


def _mcap_records(path) -> bytes:
    """Every record of an MCAP file, chunks decompressed, as text."""
    with path.open("rb") as stream:
        return b"\n".join(repr(vars(r)).encode() for r in StreamReader(stream).records)


def test_the_scenario_really_has_the_truth(run):
    """The guard of the tests below: the truth is there to find, in truth.csv's scenario."""
    sc, out = run
    text = (out / "scenario.toml").read_bytes()
    needles = _needles(sc)
    for needle in (repr(TRUE["spacecraft.ix_kgm2"]).encode(), b"acc_bias", str(SEED).encode(),
                   repr(sc.data["initial"]["spin_rpm"]).encode()):
        assert needle in text and needle in needles
    assert sc.data["initial"]["spin_rpm"] != 60.0  # the dispersion drew a spin rate
    assert sc.onboard_load()["initial_spin_rpm"] == 60.0  # the onboard load did not


@pytest.mark.parametrize("fmt", FORMATS)
def test_recording_carries_no_truth(run, fmt):
    sc, out = run
    path = out / f"telemetry.{fmt}"
    blob = path.read_bytes()
    if fmt == "mcap":
        blob += _mcap_records(path)
        assert b"isolation-case" in blob  # the grep sees the metadata: the scenario name is there
        assert b"deadband_before_sun_mrad" in blob  # and the onboard load
    found = {name for needle, name in _needles(sc).items() if needle in blob}
    assert not found, f"{path.name} carries the truth: {sorted(found)}"


def test_recording_metadata_is_the_onboard_load_only(run):
    sc, out = run
    rec = open_stream(out / "telemetry.mcap")
    assert set(rec.metadata) == {"scenario_name", ONBOARD_LOAD_KEY, "software_version",
                                 "schema_version", "message_sequence"}
    assert tomllib.loads(rec.metadata[ONBOARD_LOAD_KEY]) == {"controller": sc.onboard_load()}


def test_ground_products_show_no_truth(run, tmp_path):
    sc, out = run
    result = replay(out / "telemetry.mcap", tmp_path)
    assert result.anomalies  # the bias is seen from the telemetry alone
    needles = _needles(sc, FAULT_WORDS)
    for name in ("anomalies.json", "report.html"):
        blob = (tmp_path / name).read_bytes()
        found = {what for needle, what in needles.items() if needle in blob}
        assert not found, f"{name} shows the truth: {sorted(found)}"
