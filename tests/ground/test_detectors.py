"""The detector registry, the per-detector settings and their overrides, the shared analyses,
and the ``sdanc-ground detectors`` listing."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner

from sdanc_ground.cli.main import cli
from sdanc_ground.errors import UsageError
from sdanc_ground.ground.detectors import (
    FAMILIES,
    REGISTRY,
    DetectorConfigs,
    detector_configs,
)
from sdanc_ground.ground.detectors.registry import catalogue
from sdanc_ground.ground.events import KINDS, SEVERITIES
from sdanc_ground.settings import describe
from tests.ground.conftest import kinds


def test_every_kind_has_one_family_severity_and_config():
    assert set(REGISTRY) == set(KINDS)
    configs = DetectorConfigs()
    for kind, info in REGISTRY.items():
        assert info.family in FAMILIES, kind
        assert info.severity in SEVERITIES
        assert type(getattr(configs, info.family)) is info.config, kind
    assert set(FAMILIES) == {f.name for f in dataclasses.fields(DetectorConfigs)}


def test_every_setting_has_a_reason_and_a_default_in_its_range():
    for f in dataclasses.fields(DetectorConfigs):
        for s in describe(type(f.default)):
            assert s.reason, f"detectors.{f.name}.{s.name} has no reason"
            assert s.lo is None or s.default >= s.lo, s.name
            assert s.hi is None or s.default <= s.hi, s.name


def test_overrides_reach_the_named_field():
    cfg = detector_configs({"dissipation": {"limit_w": "3.5"}, "sun": {"neighbours": 7}})
    assert cfg.dissipation.limit_w == 3.5
    assert cfg.sun.neighbours == 7
    assert cfg.nutation == DetectorConfigs().nutation


@pytest.mark.parametrize("overrides, message", [
    ({"nope": {"x": 1}}, "unknown detector 'detectors.nope'"),
    ({"dissipation": {"nope": 1}}, "unknown key 'detectors.dissipation.nope'"),
    ({"dissipation": {"limit_w": "many"}}, "detectors.dissipation.limit_w: expected a number"),
    ({"dissipation": {"limit_w": -1}}, "detectors.dissipation.limit_w: -1 is outside"),
    ({"sun": {"neighbours": 1.5}}, "detectors.sun.neighbours: expected an integer"),
    ({"dissipation_limit_w": 2.0}, "unknown detector 'detectors.dissipation_limit_w'"),
    ({"dissipation": 2.0}, "detectors.dissipation: expected detectors.dissipation.<field>"),
])
def test_bad_overrides_are_one_line_usage_errors(overrides, message):
    with pytest.raises(UsageError) as err:
        detector_configs(overrides)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_set_changes_a_verdict_in_a_replay(passes):
    passes.sim("diss3", "dissipation-3w")
    assert "dissipation_over_limit" in kinds(passes.replay("diss3"))
    raised = passes.replay("diss3", overrides=("detectors.dissipation.limit_w=10",),
                           key="diss3-limit10")
    assert "dissipation_over_limit" not in kinds(raised)


def test_each_family_raises_only_its_kinds_on_a_damaged_pass(passes):
    from sdanc_ground.telemetry.frames import AccSample

    passes.sim("fix", "fixture")

    def gap(frames):
        s0 = next(f.sclk_ms for f in frames if isinstance(f, AccSample))
        return [f for f in frames if not (isinstance(f, AccSample)
                                          and s0 + 4000 <= f.sclk_ms < s0 + 6000)]

    view = passes.replay("fix", path=passes.doctored("fix", "fixgap2", gap), key="fixgap2").view
    raised = set()
    for family, detect in FAMILIES.items():
        for a in detect(view):
            assert REGISTRY[a.kind].family == family
            assert a.severity in (REGISTRY[a.kind].severity, "info")
            raised.add(a.kind)
    assert "telemetry_gap" in raised


def test_the_shared_analyses_are_frozen_and_per_cycle(passes):
    passes.sim("fix", "fixture")
    view = passes.replay("fix").view
    an = view.analysis
    n = len(view.t)
    for name in ("after_gap", "zcd_steps", "onboard_zcd_steps", "ht2", "hz", "effect_ratio",
                 "impulse"):
        assert getattr(an, name).shape == (n,), name
    assert an.acc_steps.shape == (n, 2)
    assert len(an.broken) == len(an.firing.gain)
    with pytest.raises(dataclasses.FrozenInstanceError):
        an.impulse = np.zeros(n)  # type: ignore[misc]
    # healthy thrusters: the delivered impulse is the commanded one
    np.testing.assert_array_equal(an.impulse,
                                  view.cycles.axial_impulse(view.params.axial_torque_nm))


def test_the_detectors_command_lists_kinds_and_settings():
    out = CliRunner().invoke(cli, ["detectors"])
    assert out.exit_code == 0, out.output
    for kind in KINDS:
        assert kind in out.output
    assert "detectors.dissipation" in out.output and "limit_w" in out.output
    doc = json.loads(CliRunner().invoke(cli, ["detectors", "--json"]).output)
    assert doc == json.loads(json.dumps(catalogue()))
    keys = {f["key"] for d in doc["detectors"].values() for f in d["fields"]}
    assert "detectors.nutation.grace_s" in keys
    limit = next(f for f in doc["detectors"]["dissipation"]["fields"] if f["key"].endswith(
        ".limit_w"))
    assert (limit["default"], limit["unit"]) == (2.5, "W")


def _late_by_loop(t, crossed, gated, half_period, late_factor):
    """The wait for a crossing as a plain sequential loop: the reference of ``_late``."""
    last, late = None, np.zeros(len(t), dtype=bool)
    for i in range(len(t)):
        if crossed[i] or not gated[i]:
            last = t[i]
        elif last is not None and t[i] - last > late_factor * half_period[i]:
            late[i] = True
    return late


def test_the_late_crossing_mask_equals_a_sequential_loop():
    from sdanc_ground.ground.detectors.zero_crossing import _late

    rng = np.random.default_rng(7)
    for _ in range(200):
        n = int(rng.integers(0, 300))
        t = np.cumsum(rng.uniform(0.01, 0.2, n))
        crossed = rng.random(n) < rng.uniform(0.0, 0.2)
        gated = rng.random(n) < rng.uniform(0.5, 1.0)
        half = rng.uniform(0.1, 3.0, n)
        factor = float(rng.uniform(0.5, 3.0))
        np.testing.assert_array_equal(_late(t, crossed, gated, half, factor),
                                      _late_by_loop(t, crossed, gated, half, factor))
