"""The thresholds of every detector: one frozen config per detector family, one field per number.

Each field is declared with :func:`~sdanc_ground.settings.setting` (default, one-line reason,
unit, valid range), so that ``--set detectors.<detector>.<field>=value`` can check it and
``sdanc-ground detectors`` can list it. ``DetectorConfigs`` holds one config per detector under
the detector's name; ``detector_configs`` builds it from the ``detectors`` table of the overrides.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

from ...errors import UsageError
from ...settings import override, setting


@dataclass(frozen=True)
class TelemetryConfig:
    """Decode damage: telemetry gaps, sequence and clock jumps, and what a gap spoils after it."""

    gap_settle_s: float = setting(10.0, "after a telemetry gap the rerun needs this long to "
                                  "settle again (the TRE's settle time)", unit="s", lo=0.0)


@dataclass(frozen=True)
class ZeroCrossingConfig:
    """Missed zero crossings of omega_x, and an onboard ZCD counter that does not follow."""

    late_factor: float = setting(1.6, "a crossing is missed when none came within this many "
                                 "expected half nutation periods", lo=1.0)
    sync_tolerance_rad_s: float = setting(1e-3, "the rerun and the onboard estimate are in sync "
                                          "while their omega_x agree to this", unit="rad/s",
                                          lo=0.0)
    merge_gap_s: float = setting(1.0, "late stretches closer than this are one event",
                                 unit="s", lo=0.0)


@dataclass(frozen=True)
class DissipationConfig:
    """Dissipated power from the growth of the transverse momentum, against the stability limit."""

    limit_w: float = setting(2.5, "the stability limit on the dissipated power at the "
                             "reference nutation (the paper)", unit="W", lo=0.0)
    reference_deg: float = setting(3.0, "the nutation at which the limit is stated (the paper: "
                                   "3 deg)", unit="deg", lo=0.0, hi=90.0)
    coast_window_s: float = setting(10.0, "length of one straight-line fit of the sink residual",
                                    unit="s", lo=0.0)
    min_window_cycles: int = setting(8, "a fit window has at least this many cycles (a slope "
                                     "needs a few points)", unit="cycles", lo=3)
    correlation_s: float = setting(1.0, "the residuals count one independent sample per this "
                                   "long (nutation ripple and estimate noise correlate them)",
                                   unit="s", lo=0.0)
    thrust_tolerance: float = setting(0.1, "the axial thrust level is known to this (the paper: "
                                      "+-10%); also the sigma when it cannot be fitted", lo=0.0)
    max_thrust_error: float = setting(0.3, "a fitted thrust level further than this from 1 is "
                                      "not believed (the fit is confounded)", lo=0.0)
    thrust_iterations: int = setting(3, "passes of the thrust-level fit (linearised in the "
                                     "J^2 term)", lo=1)
    thrust_sigma_floor: float = setting(0.01, "the fitted thrust level is no better than this "
                                        "(measured: within 1.3 % from 0.5 to 4 W)", lo=0.0)
    max_fit_nutation_deg: float = setting(8.0, "the thrust level is fitted below this nutation "
                                          "(above, the estimated amplitude degrades)", unit="deg",
                                          lo=0.0, hi=90.0)
    edge_s: float = setting(5.0, "the smoother's start and end transients: no window and no "
                            "thrust fit this close to the pass's ends", unit="s", lo=0.0)
    model_floor: float = setting(0.03, "relative sigma floor of the power: what the smoothed "
                                 "rates' amplitude error, the thrust and CM-offset dispersions "
                                 "leave (calibrated: normalized errors RMS ~1 over the "
                                 "ground-accuracy campaign)", lo=0.0)
    min_nutation_deg: float = setting(0.2, "below this nutation H_t^2 is quantization noise: no "
                                      "verdict", unit="deg", lo=0.0)
    amplitude_drift_rad_s2: float = setting(
        5e-4, "the smoothed omega_t's relative amplitude error drifts within a window at this "
        "over the spin rate (1/s; the smoother's memory lengthens as the spin falls) and reads "
        "as a growth of H_t^2, a power |D| times that whatever the true power: measured at 0 W "
        "over ground-accuracy-low, (err / |D|) Omega 2e-4 to 1.3e-3 at 3-25 rpm (6e-5 1/s at "
        "60 rpm, 1.8e-3 at 4 rpm); without it 0 W windows with 1e-3 W errors read z 2-7",
        unit="rad/s^2", lo=0.0)


@dataclass(frozen=True)
class AccelerometerConfig:
    """A dead, stuck or biased accelerometer; a misalignment off the onboard value (all causal)."""

    window_s: float = setting(1.0, "the state is evaluated at the end of each window of this "
                              "length", unit="s", lo=0.0)
    min_windows: int = setting(4, "passes shorter than this many windows are not tested",
                               unit="windows", lo=1)
    fit_s: float = setting(20.0, "the common-mode rate is fitted over the trailing this long "
                           "(a 0.05 m/s^2 bias is then found within 30 s)", unit="s", lo=1.0)
    fit_periods: float = setting(2.0, "the trailing fit spans at least this many nutation "
                                 "periods, so the centre-of-mass ripple is fitted out", lo=1.0)
    max_fit_s: float = setting(40.0, "the trailing fit is never longer than this (at low spin "
                               "the ripple is small and is bounded instead)", unit="s", lo=1.0)
    min_fit_s: float = setting(5.0, "no verdict from a trailing fit shorter than this (after "
                               "the start or a gap)", unit="s", lo=0.0)
    quantization_sigmas: float = setting(5.0, "the healthy bound allows this many sigmas of the "
                                         "fitted rate (at least the quantization floor)", lo=0.0)
    cm_offset_max_m: float = setting(0.02, "the largest centre-of-mass offset the design allows "
                                     "(the paper: 2 cm)", unit="m", lo=0.0)
    misalignment_tolerance_rad: float = setting(0.005, "the true misalignment may differ from "
                                                "the onboard one by this much (+-5 mrad) "
                                                "without an acc_failure", unit="rad", lo=0.0)
    thrust_tolerance: float = setting(0.1, "the axial thrust level is known to this (the paper: "
                                      "+-10 %): its common mode is allowed", lo=0.0)
    jump_counts: float = setting(4.0, "a common-mode step over one cycle beyond this many counts "
                                 "is a jump (a healthy pair steps at most one)", unit="counts",
                                 lo=1.0)
    frozen_other_counts: int = setting(2, "frozen: one counter unchanged while the other "
                                       "(less the thrust) spans this many counts (a healthy "
                                       "pair spans at most one meanwhile)", unit="counts", lo=1)
    frozen_majority: float = setting(0.5, "a counter is blamed as frozen when frozen in more "
                                     "than this fraction of the cycles since it first was (a "
                                     "bias on the other only flickers it)", lo=0.0, hi=1.0)
    history_s: float = setting(10.0, "the healthy misalignment for the blame is the rerun's this "
                               "long before the trailing fit that first saw the fault", unit="s",
                               lo=0.0)
    merge_gap_s: float = setting(15.0, "fault windows closer than this are one event (stuck "
                                 "bits come and go)", unit="s", lo=0.0)
    persistence_s: float = setting(3.0, "a fault must last this long to be an event; the blame "
                                   "uses only these first seconds (causal)", unit="s", lo=0.0)
    misalignment_settle_s: float = setting(30.0, "the rerun's misalignment estimate is not "
                                           "read before this (its transient)", unit="s",
                                           lo=0.0)
    misalignment_window_s: float = setting(30.0, "the misalignment is fitted over the trailing "
                                           "this long at least (and at least fit_periods "
                                           "nutation periods)", unit="s", lo=1.0)
    misalignment_max_s: float = setting(90.0, "the misalignment fit is never longer than this",
                                        unit="s", lo=1.0)
    misalignment_min_offset_rad: float = setting(0.001, "a misalignment off the onboard value "
                                                 "by less than this is not reported (the TRE "
                                                 "absorbs it)", unit="rad", lo=0.0)
    misalignment_sigmas: float = setting(5.0, "and it must be off by this many of its sigmas",
                                         lo=0.0)
    misalignment_sigma_floor_rad: float = setting(5e-5, "added to the fit's sigma in quadrature "
                                                  "(the spin rate's and the ripple model's "
                                                  "share)", unit="rad", lo=0.0)
    min_spin_rpm: float = setting(2.0, "below this spin the misalignment drift is too small to "
                                  "estimate it", unit="rpm", lo=0.0)


@dataclass(frozen=True)
class SunConfig:
    """Missing and spurious sun pulses against the local pulse period."""

    neighbours: int = setting(5, "the local period is the median of this many intervals each "
                              "side", unit="intervals", lo=1)
    trusted_offset_rev: float = setting(0.1, "the spin estimate is trusted where it puts the "
                                        "neighbouring pulses within this of whole revolutions",
                                        unit="rev", lo=0.0, hi=0.5)
    short_ratio: float = setting(0.8, "an interval shorter than this many periods is short (a "
                                 "spurious pulse splits one)", lo=0.0, hi=1.0)
    whole_tolerance: float = setting(0.2, "two short intervals add up to whole periods within "
                                     "this", unit="periods", lo=0.0, hi=0.5)
    final_gap_periods: float = setting(3.0, "a last gap longer than this many periods is a "
                                       "dropout", unit="periods", lo=1.0)


@dataclass(frozen=True)
class ThrustersConfig:
    """Axial commands below the minimum on-time, and firings without their commanded effect."""

    min_on_merge_gap_s: float = setting(1.0, "short commands closer than this are one event",
                                        unit="s", lo=0.0)
    window_s: float = setting(10.0, "the effect ratio is fitted per window of this length",
                              unit="s", lo=0.0)
    min_window_cycles: int = setting(10, "a fit window has at least this many cycles",
                                     unit="cycles", lo=9)
    min_firings: int = setting(5, "a window with fewer firings is not fitted", lo=1)
    max_duty: float = setting(0.6, "above this duty the firings lock to the nutation phase and "
                              "cannot be told from dissipation: not used", lo=0.0, hi=1.0)
    max_sigma: float = setting(0.25, "a window whose effect ratio is less certain than this "
                               "gives no verdict", lo=0.0)
    healthy_ratio: float = setting(0.5, "broken while the ratio is clearly (sigmas) below this, "
                                   "healthy again only when clearly above it", lo=0.0, hi=1.0)
    sigmas: float = setting(3.0, "how clearly: this many sigmas of the fitted ratio", lo=0.0)
    max_abs_ratio: float = setting(1.5, "a broken thruster's ratio is clipped to +- this before "
                                   "it rescales the impulse", lo=0.0)
    wrong_sign_ratio: float = setting(-0.3, "a ratio below this is reported as the wrong sign, "
                                      "above as missing", hi=0.0)


@dataclass(frozen=True)
class SpinDownConfig:
    """Where the spin-down must end (the mission's target, not the onboard parameter)."""

    target_spin_rpm: float = setting(1.0, "the spin rate the spin-down must end at", unit="rpm",
                                     lo=0.0)
    tolerance: float = setting(0.02, "the allowed relative error of the final spin rate",
                               lo=0.0)
    final_average_s: float = setting(5.0, "the final rate is the best estimate averaged over "
                                     "this long after the thrusters stop", unit="s", lo=0.0)


@dataclass(frozen=True)
class NutationConfig:
    """The nutation above the deadband and not coming down."""

    trend_s: float = setting(30.0, "the nutation must come down over this long (the controller "
                             "removes 2 deg in about 40 s at 60 rpm); also the persistence",
                             unit="s", lo=0.0)
    grace_s: float = setting(300.0, "above the deadband longer than this is an event whatever "
                             "the trend", unit="s", lo=0.0)
    deadband_margin: float = setting(1.25, "the limit is the deadband (or the rate-floor angle) "
                                     "times this", lo=1.0)
    margin_deg: float = setting(0.05, "plus this much nutation", unit="deg", lo=0.0)
    merge_gap_s: float = setting(10.0, "stretches closer than this are one event", unit="s",
                                 lo=0.0)


@dataclass(frozen=True)
class DivergenceConfig:
    """TRE innovations beyond their expected spread, and rising."""

    innovation_factor: float = setting(5.0, "innovations whose windowed RMS exceeds this many "
                                       "times the modelled spread diverge", lo=0.0)
    model_error_factor: float = setting(8.0, "the TRE's own modelling error keeps innovations "
                                        "this many times above pure quantization", lo=1.0)
    window_s: float = setting(10.0, "the RMS window of the innovations", unit="s", lo=0.0)
    settle_windows: int = setting(2, "windows after the start or a gap that are the TRE's own "
                                  "transient", unit="windows", lo=0)
    min_windows: int = setting(3, "passes shorter than this many windows cannot tell a settled "
                               "level from a rise", unit="windows", lo=1)
    lookback_s: float = setting(30.0, "the settled level is the smallest RMS over this long "
                                "before", unit="s", lo=0.0)
    rise_factor: float = setting(3.0, "rising: more than this many times the settled level",
                                 lo=1.0)
    persistence_s: float = setting(5.0, "a divergence must last this long to be an event",
                                   unit="s", lo=0.0)
    merge_gap_s: float = setting(5.0, "stretches closer than this are one event", unit="s",
                                 lo=0.0)


@dataclass(frozen=True)
class MismatchConfig:
    """The rerun's commands or estimates differ from the telemetered onboard ones."""

    merge_gap_s: float = setting(30.0, "differing cycles closer than this are one event",
                                 unit="s", lo=0.0)
    resync_grid_steps: float = setting(50.0, "after a resync from schema-1.0.0 housekeeping "
                                       "(values on the DBC grid) the rerun's estimates agree "
                                       "with the onboard to this many grid steps",
                                       unit="grid steps", lo=0.0)


@dataclass(frozen=True)
class DetectorConfigs:
    """One config per detector family, under the name ``--set detectors.<name>.<field>`` uses."""

    telemetry: TelemetryConfig = TelemetryConfig()
    zero_crossing: ZeroCrossingConfig = ZeroCrossingConfig()
    dissipation: DissipationConfig = DissipationConfig()
    accelerometer: AccelerometerConfig = AccelerometerConfig()
    sun: SunConfig = SunConfig()
    thrusters: ThrustersConfig = ThrustersConfig()
    spin_down: SpinDownConfig = SpinDownConfig()
    nutation: NutationConfig = NutationConfig()
    divergence: DivergenceConfig = DivergenceConfig()
    mismatch: MismatchConfig = MismatchConfig()


def detector_configs(overrides: Mapping[str, Mapping[str, object]]) -> DetectorConfigs:
    """The detector configs with ``overrides`` (detector name -> field -> value) applied.

    Raises UsageError (one line, naming ``detectors.<detector>.<field>``) for an unknown
    detector or field, a value of the wrong type or outside the field's range.
    """
    configs = DetectorConfigs()
    names = [f.name for f in dataclasses.fields(DetectorConfigs)]
    changes = {}
    for name, values in overrides.items():
        if name not in names:
            raise UsageError(f"unknown detector 'detectors.{name}'; known: {', '.join(names)}")
        if not isinstance(values, Mapping):
            raise UsageError(f"detectors.{name}: expected detectors.{name}.<field>=value")
        changes[name] = override(getattr(configs, name), values, f"detectors.{name}")
    return dataclasses.replace(configs, **changes)
