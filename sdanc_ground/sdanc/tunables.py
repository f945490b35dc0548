"""The onboard controller's tunables: gates, gains and thresholds that are design choices.

``Sdanc(params, tunables=SdancTunables())``. A what-if rerun varies a field with
``--set sdanc.<field>=value`` (``settings.override(SdancTunables(), {...}, "sdanc")``); the
defaults are the flight values, with which the closed loop reproduces the paper.

What is not here, and why: the onboard parameter load (inertias, deadbands, k_s, the ZCD
threshold, settle times...) is ``params.ControllerParams``; the paper's own numbers (its mu4
weight, Table 1's nutation per rpm, the k1 = 4.69 / k2 = 3.40 calibration target, the list of
modelling errors that the gain calibration is solved against) stay constants in ``gain_comp``;
the gain table's grid is the flight table's format; mode bits and counter widths are the wire
contract. None of those is a tuning knob.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..settings import setting


@dataclass(frozen=True)
class SdancTunables:
    """Tunables of ACC READ, ZCD, SRE, the sun / zero-crossing event chains and GAIN COMP."""

    # --- ACC READ: accelerometer fault detection --------------------------------------------
    acc_frozen_counts: int = setting(
        16, "a sensor that stays still while the other moves this far is frozen", unit="counts",
        lo=1)
    acc_disagree_window: int = setting(
        20, "window of the common-mode check (1 s at 20 Hz: longer than a firing)",
        unit="cycles", lo=2)
    acc_disagree_counts: float = setting(
        10.0, "common-mode change tolerated over the window beyond quantization", unit="counts",
        lo=0.0)
    acc_disagree_fraction: float = setting(
        0.05, "extra common-mode tolerance per differential motion (a 2 cm c.o.m. offset is 2%)",
        lo=0.0)
    acc_disagree_persist: int = setting(
        10, "consecutive cycles over the tolerance before a sensor is dropped", unit="cycles",
        lo=1)

    # --- ZCD --------------------------------------------------------------------------------
    zcd_hysteresis: float = setting(
        0.2, "arm / confirm a crossing beyond this fraction of omega_t_hat on each side",
        lo=0.0, hi=1.0)
    zcd_min_spacing: float = setting(
        0.5, "crossings closer than this fraction of the half nutation period are discarded "
        "(tolerates a spin estimate 33% low)", lo=0.0, hi=1.0)

    # --- SRE --------------------------------------------------------------------------------
    sre_acquisition_events: int = setting(
        3, "confirmed events corrected with the growing-memory gain max(k_s, 1/(n+1))",
        unit="events", lo=0)
    sre_event_gate: float = setting(
        0.5, "an event whose predicted rotation is further than this fraction of 2 p pi "
        "re-anchors instead of correcting (a missed pulse or crossing)", lo=0.0, hi=1.0)
    sre_alpha_floor: float = setting(
        0.5, "|alpha| in k6 is floored at this fraction of the nominal spin-down acceleration "
        "while thrusting (eq. 39 cannot learn from alpha = 0)", lo=0.0)

    # --- sun pulse chain --------------------------------------------------------------------
    sun_consistency: float = setting(
        0.05, "successive sun intervals must agree to this fraction", lo=0.0)
    sun_expected_tolerance: float = setting(
        0.40, "a sun interval further than this fraction from 2 pi / Omega_hat is inconsistent",
        lo=0.0)
    sun_pulses_to_enable: int = setting(
        3, "consistent pulses (two consistent intervals) before the sun sensor feeds the SRE",
        unit="pulses", lo=1)

    # --- zero-crossing chain ----------------------------------------------------------------
    zcd_consistency: float = setting(
        0.10, "successive midpoint intervals must agree to this fraction to be consistent",
        lo=0.0)
    zcd_accept: float = setting(
        0.25, "a midpoint interval further than this fraction from the one before corrects "
        "nothing (displaced or half-lost crossing): the SRE re-anchors", lo=0.0)
    zcd_restart_jump: float = setting(
        0.02, "an SRE correction larger than this fraction of the rate restarts the crossing "
        "chain (the TRE's phase lag changed with its Omega error)", lo=0.0)
    x4_rescale_max: float = setting(
        2.0, "bound of the x4 rescale factor at an SRE correction (keeps the learnt drift)",
        lo=1.0)

    # --- spin estimate validity -------------------------------------------------------------
    spin_valid_crossings: int = setting(
        3, "consistent midpoint intervals in a row before a ZCD-fed estimate is valid",
        unit="intervals", lo=0)
    spin_valid_error: float = setting(
        0.02, "... and the last SRE correction below this fraction of the event's 2 p pi",
        lo=0.0)
    stale_intervals: float = setting(
        4.0, "the estimate goes stale after this many expected event intervals without an "
        "accepted event", unit="intervals", lo=0.0)
    stale_min_s: float = setting(
        10.0, "... but never sooner than this", unit="s", lo=0.0)

    # --- GAIN COMP --------------------------------------------------------------------------
    k4_boost: float = setting(
        0.5, "fraction of the critically damping k4 added at t = 0 by the decaying term (speeds "
        "up the misalignment estimate)", lo=0.0)
