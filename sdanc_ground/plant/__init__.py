"""The true physical world (DESIGN.md principle 3): only this package knows the true state.

Modules, one job each: ``dynamics`` (Euler + energy sink + attitude kinematics, the RHS),
``integrator`` (fixed-step RK4 split at thruster edges; the step policy and its accuracy study),
``actuators`` (thruster torques about the true centre of mass), ``accelerometers`` and ``faults``
(specific force to wrapping counts), ``sun_sensor`` (pulse edges), ``initial`` (scenario to initial
state) and ``plant`` (the ``Plant`` composing them).
"""

from .faults import AccFault
from .integrator import StepPolicy
from .plant import Plant, TruthSample, plant_from_scenario

__all__ = ["AccFault", "Plant", "StepPolicy", "TruthSample", "plant_from_scenario"]
