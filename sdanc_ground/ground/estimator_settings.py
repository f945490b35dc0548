"""Tunables of the ground estimators, reachable by ``--set smoother.<field>`` and
``--set spin_fit.<field>``. Defaults are the values the estimators were tuned with on the
nominal spin-down against the simulator's truth; each field says why it has its value."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

from ..errors import UsageError
from ..sdanc.tunables import SdancTunables
from ..settings import override, setting


@dataclass(frozen=True)
class SmootherSettings:
    """The fixed-interval smoother's noise model and its iterations with the spin fit."""

    rate_psd: float = setting(
        2e-8, "process noise on omega_x, omega_y per unit spin rate: unmodelled torques and "
        "inertia error grow with the spin", unit="(rad/s)^2/s per rad/s", lo=0.0)
    bias_psd: float = setting(
        1e-7, "room for the slow unmodelled drift of the bias state (spin and misalignment "
        "errors feeding x3' = Omega^2 x4) that would otherwise leak into omega_x at low spin",
        unit="(rad/s)^2/s", lo=0.0)
    misalign_psd: float = setting(
        1e-16, "the misalignment state is nearly constant over a pass", unit="1/s^3", lo=0.0)
    iterations: int = setting(
        2, "smooth / fit rounds before the last smoothing: the second round moves the spin by "
        "far less than its sigma", lo=1, hi=10)
    large_angle_iterations: int = setting(
        8, "smooth / fit rounds at most where the nutation passes sink_model_max_nutation_deg: "
        "the first round expects no sink there, so the second starts from a spin 20 % wrong at "
        "38 deg on the unstable 4 W pass, and the rounds converge slowly (its 31 deg window's "
        "power: +2.6 % after 2 rounds, +0.9 % once converged, after 6); they stop once the spin "
        "moves by less than converged_sigmas", lo=1, hi=20)
    converged_sigmas: float = setting(
        0.1, "a large-angle pass's rounds have converged when no settled sample's spin (past the "
        "smoother's end transients, sink_end_taus, and outside gaps) moved by more than this "
        "share of its sigma in the last round", lo=0.0)
    sink_model_max_nutation_deg: float = setting(
        10.0, "above this nutation the first round (smoothed on the prior spin, which the onboard "
        "estimate makes wrong by up to 10 % at 30 deg) expects no sink effect on the spin; later "
        "rounds, smoothed on the fitted spin, read it there too (sink_large_angle_rel)",
        unit="deg", lo=0.0, hi=90.0)
    sink_end_taus: float = setting(
        2.0, "the sink's share of the spin acceleration is read off the 10 s slope of the "
        "smoothed H_t^2, which at the pass's ends carries the smoother's end transient "
        "(start_rel, end_rel): until it has decayed by this many filter time constants (to "
        "e^-2 of itself), and half the window beyond, it is trusted only to sink_end_rel",
        lo=0.0)
    sink_end_rel: float = setting(
        1.0, "relative one-sigma of the sink's share of the spin acceleration near the pass's "
        "ends (sink_end_taus), so the events there overrule an end transient read as a sink "
        "(with spin_fit.min_scatter 0.01, the spin over the last three sun pulses read z RMS "
        "3.5 over 20 ground-accuracy runs without it, 1.1 with it)", lo=0.0)
    sink_large_angle_rel: float = setting(
        0.5, "relative one-sigma of the sink's share of the spin acceleration above "
        "sink_model_max_nutation_deg (read there from the second round on): it is read off the "
        "smoothed H_t^2, whose growth a spin error of 1 % already bends, so the zero crossings "
        "must be able to overrule it", lo=0.0)
    omega_x_model_rel: float = setting(
        5e-4, "relative one-sigma floor of omega_x (of omega_t): the misalignment and CM-offset "
        "errors the smoother cannot see where nothing else below applies (fitted with the terms "
        "below over 20 runs each of ground-accuracy and ground-accuracy-low; errors 0.05-0.2 % "
        "in the middle of passes at 10-27 rpm without dissipation)", lo=0.0)
    omega_y_model_rel: float = setting(
        5e-4, "the same for omega_y (the same fit: its errors read alike)", lo=0.0)
    nutation_model_rel: float = setting(
        4.5e-4, "relative one-sigma floor of the nutation angle: the amplitude share of the "
        "rates' model errors (the same fit)", lo=0.0)
    sink_lag_rad: float = setting(
        1.2, "the TRE model has no energy sink, so the smoothed rates lag the sink's growth "
        "(relative rate k, 1/s) by this much spin phase: a relative error k * this / Omega; "
        "measured (err / omega_t) Omega / k = 1.15-1.3 over 35-66 rpm at 0.3-0.9 W", unit="rad",
        lo=0.0)
    sink_amplitude_share: float = setting(
        0.1, "the share of that lag in the rates' amplitude, which the nutation angle takes (the "
        "lag is one of phase: with all of it the nutation read z 0.15 at 35-45 rpm and 0.9 W)",
        lo=0.0, hi=1.0)
    firing_rel: float = setting(
        0.0075, "the share of the axial impulses within one filter time constant either side "
        "that stays in omega_x, omega_y: the thrust level's error (+-10 %, one number per pass, "
        "coherent over a nutation control arc) which the smoother, with no state for it, "
        "corrects only within its time constant (fitted as omega_x_model_rel; 0.13 of the "
        "thrust error's 5.8 % one-sigma)", lo=0.0)
    low_spin_model_rad2_s2: float = setting(
        5e-4, "a relative model error of this / Omega^2 that grows as the spin falls (torques the "
        "TRE model omits force the nutation by tau / (I lambda) against an omega_t that falls "
        "with Omega; the same fit: 5 % at 1 rpm)", unit="(rad/s)^2", lo=0.0)
    start_rel: float = setting(
        0.0355, "relative one-sigma of omega_x, omega_y at the pass's first sample, decaying at "
        "the filter's time constant (GainTable.tau_s: 2.5 s at 24 rpm, 18 s at 6 rpm): the start "
        "state fitted over the first nutation periods is off by what the model omits there "
        "(measured 0.3-11 % by run, RMS 4.5 %; the same fit)", lo=0.0)
    end_rel: float = setting(
        0.084, "the same at the pass's last sample: the smoothed state there is the filter's, "
        "which has not seen its latest errors corrected (measured 2-30 % by run; the same fit)",
        lo=0.0)
    gap_rel: float = setting(
        1.0, "relative one-sigma of omega_x, omega_y inside a telemetry gap, of the rates' "
        "amplitude at its edges, decaying at the filter's time constant either side: the "
        "smoother reads the accumulators joined across the gap as data (garbage.blf, a 7 s gap "
        "at 60 rpm: the nutation read 0.03-0.26 deg for a true 2.9, at a sigma of 5e-4 deg; "
        "1.95 for 2.67 just after it)", lo=0.0)
    gap_edge_taus: float = setting(
        3.0, "the rates' amplitude a gap's sigma takes is the largest within this many filter "
        "time constants of the gap's edges: beyond them the smoother has recovered", lo=0.0)
    sun_jitter_per_rad: float = setting(
        0.5, "one-sigma wobble of a sun pulse's spin phase per rad of nutation (theta * "
        "tan(elevation)): 0.5 covers sun elevations up to about 25 deg", unit="rad/rad", lo=0.0)


@dataclass(frozen=True)
class SpinFitSettings:
    """The spin fit's weights, floors, knots and outlier rejection."""

    sun_timing_sigma_s: float = setting(
        20e-6, "one-sigma timing error of a sun-pulse leading edge (us quantization and edge "
        "jitter)", unit="s", lo=0.0)
    crossing_systematic: float = setting(
        1e-5, "relative one-sigma floor of a spin fitted to zero crossings only (the firing "
        "phase residue; calibrated over the ground-accuracy campaign)", lo=0.0)
    sink_model_s: float = setting(
        2.0, "one-sigma error of a spin fitted to zero crossings only, per rad/s^2 of the "
        "energy sink's share of the spin acceleration (that share is read off the smoothed "
        "H_t^2 over 10 s; calibrated over the ground-accuracy campaign)", unit="s", lo=0.0)
    min_events_for_scatter: int = setting(
        20, "events of one kind needed before their observed scatter replaces their a-priori "
        "sigma", lo=2)
    min_scatter: float = setting(
        0.01, "the smallest observed scatter of a kind of event, relative to its a-priori "
        "sigma, that is believed (with at least min_events_for_scatter of them): the sun "
        "pulses' scatter with the wobble fitted is 0.006-0.02 of it (40 campaign runs); at 0.05 "
        "the ground-accuracy spin read z RMS 0.80, at 0.01 0.95", lo=1e-4, hi=1.0)
    firing_phase_rel: float = setting(
        0.1, "relative one-sigma of the axial firings' nutation phase (read off the smoothed "
        "states) in a spin fitted to zero crossings only: at low spin few crossings share the "
        "firing arc of a nutation control", lo=0.0)
    firing_phase_window_s: float = setting(
        30.0, "the firings' net phase rate is taken over this window: a firing arc's phase error "
        "biases the crossing-only spin as long as the fit holds its level (knots 10 s apart at "
        "one slope: about three knot intervals)", unit="s", lo=0.1)
    sun_wobble_residual: float = setting(
        0.015, "with the wobble fitted (sun_wobble) and fewer than min_events_for_scatter pulses "
        "(low spin: one a minute at 1 rpm), the share of their a-priori sigma (the unfitted "
        "wobble, smoother.sun_jitter_per_rad) taken to remain: the pulses' scatter with the "
        "wobble fitted is 0.006-0.02 of it (40 campaign runs); the low-spin runs with 6-18 "
        "pulses read z RMS 0.2-0.4 at 0.03, 0.4-0.75 at 0.015", lo=0.0, hi=1.0)
    alpha_change_sigma: float = setting(
        2e-6, "how much the spin acceleration may wander between knots at constant thrust (the "
        "omega_x omega_y term of eq. 31 and the sink average out over a knot)", unit="rad/s^2",
        lo=0.0)
    knot_spacing_s: float = setting(
        10.0, "longest knot interval where events are dense: a constant thrust is exact between "
        "switches, 10 s follows the sink's slow change", unit="s", lo=0.1)
    large_angle_knot_spacing_s: float = setting(
        2.0, "knot interval where the nutation is above smoother.sink_model_max_nutation_deg, "
        "stretched to hold large_angle_events_per_knot events: the sink there bends the spin "
        "(on the unstable 4 W pass its acceleration goes from -0.09 to -0.38 rad/s^2 within "
        "10 s at 36-58 deg), and a 10 s chord misses that curve by tenths of rad/s, so the "
        "crossings it cannot fit were rejected and the 38 deg window's power read +10 %",
        unit="s", lo=0.1)
    large_angle_events_per_knot: int = setting(
        2, "events a knot interval holds at least where the nutation is large (one per knot "
        "follows each crossing's timing error: the 4 W pass's spin then erred by 1.8 rad/s at "
        "its end)", lo=1)
    large_angle_join_s: float = setting(
        10.0, "stretches of large nutation this close are one span of dense knots: the nutation "
        "angle of an asymmetric body swings at twice the nutation rate and flickers across the "
        "limit", unit="s", lo=0.0)
    max_knot_spacing_s: float = setting(
        120.0, "longest knot interval where events are sparse (low spin: minutes per crossing)",
        unit="s", lo=1.0)
    count_tolerance: float = setting(
        0.3, "an interval between two events counts as one revolution (one half nutation turn) "
        "when the prior spin puts it within this fraction of one; otherwise (a dropout or a "
        "spurious event) it ends the span of counted events", lo=0.01, hi=0.5)
    outlier_sigmas: float = setting(
        5.0, "an event whose residual exceeds this many sigmas is rejected (a spurious or "
        "missed event)", lo=1.0)


@dataclass(frozen=True)
class WorkerSettings:
    """The forked workers that run the rerun beside the smoother (``--set worker.<field>``).

    A worker that delivers nothing within floor_s + per_cycle_s * cycles is killed and the rerun
    done in-process, with the same result; so are the workers that draw the report and write
    the tables (report_s)."""

    floor_s: float = setting(
        60.0, "a short pass may still wait for a loaded machine: never time out sooner",
        unit="s", lo=0.1)
    per_cycle_s: float = setting(
        2e-3, "the rerun costs 20-50 us a cycle on the 2-core reference machine: 40x margin",
        unit="s", lo=0.0)
    rerun_segment_min_s: float = setting(
        300.0, "a pass is cut into one rerun segment per core (at onboard snapshots) only where "
        "each is this long: forking and joining cost ~0.1 s, a 300 s segment ~0.3 s of stepping",
        unit="s", lo=1.0)
    per_byte_s: float = setting(
        1e-6, "decoding costs 0.1-0.25 us a byte (MCAP, BLF) on the 2-core reference machine: "
        "a decode worker silent for floor_s + this per byte has stalled (4x margin)", unit="s",
        lo=0.0)
    mapped_block_bytes: int = setting(
        1 << 20, "the smoothing worker takes blocks from this size on straight from the system "
        "(a 6 h pass's per-cycle arrays are 3.5 MB): its peak drops by 50 MB there, for a few "
        "tenths of a second of page faults", unit="B", lo=4096)
    decode_ahead_max_mb: float = setting(
        64.0, "inputs up to this size are decoded in a worker while the analysis stack is "
        "imported (~1 s): the decoded columns travel back through a pipe, a copy held twice "
        "for a moment (about 1.5x the MCAP size; a 6 h MCAP is 37 MB)", unit="MiB", lo=0.0)
    report_s: float = setting(
        600.0, "the report's figures and the tables take seconds whatever the pass length (half "
        "of reconstruction.mcap about 1 s a pass-hour): a worker drawing or writing them silent "
        "this long has stalled (it is killed and its product made in-process)", unit="s",
        lo=0.1)
    mcap_split_min_chunks: int = setting(
        8, "reconstruction.mcap is written in two halves on two cores from this many telemetry "
        "chunks (1 MiB each, about 2 min of pass): below, the half's fork and the copy of its "
        "part cost about what they save", unit="chunks", lo=2)


@dataclass(frozen=True)
class ResyncSettings:
    """Where the rerun restarts from the telemetered state after a discontinuity, and when it
    matches the onboard again (``--set resync.<field>``)."""

    search_s: float = setting(
        10.0, "the first cycle with housekeeping after a discontinuity is looked for this long; "
        "none sooner and the rerun is said not to be resynchronised", unit="s", lo=0.0)
    snapshot_search_s: float = setting(
        60.0, "the first complete onboard snapshot after a discontinuity is looked for this long "
        "(the onboard sends one every telemetry.state_period_s, 30 s: twice that)", unit="s",
        lo=0.0)
    hold_s: float = setting(
        10.0, "the rerun matches again once its spin and axial commands agree with the onboard "
        "this long (the TRE settle time)", unit="s", lo=0.0)
    spin_match_rad_s: float = setting(
        5e-4, "spin agreement that counts as matching: 50 housekeeping grid steps, what a "
        "restart from schema-1.0.0 housekeeping reaches once the TRE settled", unit="rad/s",
        lo=0.0)
    rate_match_rad_s: float = setting(
        5e-4, "transverse-rate agreement that counts as matching (as spin_match_rad_s)",
        unit="rad/s", lo=0.0)
    again_s: float = setting(
        600.0, "a restart from schema-1.0.0 housekeeping misses internal estimator state: a "
        "command difference this soon after it restarts the rerun again there", unit="s",
        lo=0.0)
    again_max: int = setting(
        5, "restarts again per pass at most (each reruns the pass; a difference that persists "
        "past them is a mismatch)", lo=0, hi=50)


@dataclass(frozen=True)
class EstimatorSettings:
    """Every tunable of the estimate stage: the ground estimators' and the rerun SDANC's
    (``--set sdanc.<field>``: a what-if rerun with other onboard gates and thresholds)."""

    smoother: SmootherSettings = SmootherSettings()
    spin_fit: SpinFitSettings = SpinFitSettings()
    worker: WorkerSettings = WorkerSettings()
    sdanc: SdancTunables = SdancTunables()
    resync: ResyncSettings = ResyncSettings()


def estimator_settings(overrides: Mapping[str, Mapping[str, object]]) -> EstimatorSettings:
    """EstimatorSettings with ``--set smoother.<field>``, ``spin_fit.<field>`` and
    ``sdanc.<field>`` values applied.

    ``overrides`` maps a section name to its field values; an unknown section or field, or a
    value of the wrong type or range, raises UsageError naming the key.
    """
    base = EstimatorSettings()
    known = {f.name: f for f in fields(EstimatorSettings)}
    changes = {}
    for section, values in overrides.items():
        if section not in known:
            raise UsageError(f"unknown estimator '{section}'; known: {', '.join(known)}")
        changes[section] = override(getattr(base, section), values, section)
    return replace(base, **changes)
