"""The onboard SDANC: ACC READ, TRE, GAIN COMP, ZCD, SRE, NCL, TL and the spin-down logic.

Pure deterministic code on plain inputs (``CycleInput``); imports neither ``plant`` nor
``telemetry``. ``Sdanc(params, tunables).step(inp) -> (CycleOutput, SdancDebug)``; the gates and
thresholds are the fields of ``SdancTunables``.
"""

from .controller import Sdanc, SdancDebug
from .gain_comp import GainSchedule, gains_at, riccati_gains, two_state_ratio, two_state_response
from .interfaces import CycleInput, CycleOutput, SunPulseEdge
from .tunables import SdancTunables

__all__ = [
    "CycleInput",
    "CycleOutput",
    "GainSchedule",
    "Sdanc",
    "SdancDebug",
    "SdancTunables",
    "SunPulseEdge",
    "gains_at",
    "riccati_gains",
    "two_state_ratio",
    "two_state_response",
]
