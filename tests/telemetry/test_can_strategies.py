"""Hypothesis strategies of frames within the wire contract (shared by the CAN and stream tests)."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from sdanc_ground.telemetry.contract import on_grid
from sdanc_ground.telemetry.frames import (
    AccSample,
    AxialCommand,
    ClockCorrelation,
    Housekeeping,
    SpinThrusterState,
    SunPulse,
)

U32 = st.integers(0, 2**32 - 1)
_f = st.floats(allow_nan=False, allow_infinity=False)

acc_samples = st.builds(AccSample, st.integers(0, 255), U32, st.integers(0, 1023),
                        st.integers(0, 1023), st.booleans(), st.booleans())
sun_pulses = st.builds(SunPulse, st.integers(0, 2**32 * 1000 - 1), st.integers(0, 2**22 - 1))
axial_commands = st.builds(AxialCommand, U32, st.sampled_from([-1, 1]), st.integers(0, 65535))
spin_states = st.builds(SpinThrusterState, U32, st.booleans())
housekeeping = st.builds(
    Housekeeping, U32,
    st.floats(0.0, 20.0), st.floats(-0.065, 0.065), st.floats(-2.6, 2.6), st.floats(-2.6, 2.6),
    st.floats(-0.065, 0.065), st.floats(0.0, 819.0), st.integers(0, 15),
    st.integers(0, 65535), st.integers(0, 65535),
).map(on_grid)
clock_correlations = st.builds(ClockCorrelation, U32, st.integers(0, 2**32 * 10**9 - 1))

any_frame = st.one_of(acc_samples, sun_pulses, axial_commands, spin_states, housekeeping,
                      clock_correlations)
frame_lists = st.lists(any_frame, min_size=1, max_size=40)


@given(housekeeping)
def test_housekeeping_strategy_is_on_grid(frame) -> None:
    assert on_grid(frame) == frame
