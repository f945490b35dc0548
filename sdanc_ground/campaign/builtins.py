"""The built-in campaign specs (``sdanc-ground campaigns`` lists them). Same format as a file."""

from __future__ import annotations

from typing import Any

_THRUST_10PCT = {"dist": "uniform", "lo": -0.1, "hi": 0.1}
# |offset| <= 2 cm: each component within +-2 cm / sqrt(3)
_CM_2CM = {"dist": "uniform", "lo": -0.0115, "hi": 0.0115}

BUILTIN_SPECS: dict[str, dict[str, Any]] = {
    "stability-margin": {
        "description": "60 rpm, 3 deg, 120 s: P(stable) vs dissipated power 1.5-3.5 W; thrust "
                       "level +-10 %, CM offset <= 2 cm and accelerometer misalignment dispersed",
        "base": "paper-fig8-9",
        "runs": 20,
        "seed": 2024,
        "sweep": {"dissipation.power_w": [1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0, 3.25, 3.5]},
        "dispersions": {
            "actuators.axial_thrust_error": _THRUST_10PCT,
            "spacecraft.cm_offset_m": _CM_2CM,
            "sensors.acc_misalignment_mrad": {"dist": "normal", "mean": 12.0, "sd": 1.0,
                                              "lo": 9.0, "hi": 15.0},
        },
    },
    "spin-down-dispersed": {
        "description": "the nominal 900 s spin-down over the paper's initial conditions "
                       "(60-70 rpm, up to 5 deg) and sensor/actuator dispersions",
        "base": "nominal",
        "runs": 100,
        "seed": 7,
        "dispersions": {
            "initial.spin_rpm": {"dist": "uniform", "lo": 60.0, "hi": 70.0},
            "initial.nutation_deg": {"dist": "uniform", "lo": 0.5, "hi": 5.0},
            "initial.nutation_phase_deg": {"dist": "uniform", "lo": -180.0, "hi": 180.0},
            "actuators.axial_thrust_error": {"dist": "uniform", "lo": -0.05, "hi": 0.05},
            "actuators.spin_thrust_error": {"dist": "uniform", "lo": -0.05, "hi": 0.05},
            "spacecraft.cm_offset_m": _CM_2CM,
            "sensors.acc_misalignment_mrad": {"dist": "normal", "mean": 12.0, "sd": 1.0,
                                              "lo": 9.0, "hi": 15.0},
        },
    },
    "ground-accuracy": {
        "description": "dispersed 150 s spin-downs replayed on the ground (35-70 rpm, 1-5 deg, "
                       "0-1 W, thrust +-10 %, misalignment, CM offset, sun): best-estimate "
                       "errors against truth and normalized errors (error / sigma)",
        "base": "nominal",
        "runs": 50,
        "seed": 11,
        "set": {"duration_s": 150.0},
        "dispersions": {
            "initial.spin_rpm": {"dist": "uniform", "lo": 35.0, "hi": 70.0},
            "initial.nutation_deg": {"dist": "uniform", "lo": 1.0, "hi": 5.0},
            "initial.nutation_phase_deg": {"dist": "uniform", "lo": -180.0, "hi": 180.0},
            "dissipation.power_w": {"dist": "uniform", "lo": 0.0, "hi": 1.0},
            "actuators.axial_thrust_error": _THRUST_10PCT,
            "actuators.spin_thrust_error": _THRUST_10PCT,
            "spacecraft.cm_offset_m": _CM_2CM,
            "sun.elevation_deg": {"dist": "uniform", "lo": -30.0, "hi": 30.0},
            "sun.eclipse_exit_s": {"dist": "uniform", "lo": 0.0, "hi": 100.0},
            "sensors.acc_misalignment_mrad": {"dist": "normal", "mean": 12.0, "sd": 2.0,
                                              "lo": 7.0, "hi": 17.0},
        },
    },
    "ground-accuracy-low": {
        "description": "the low-spin end of ground-accuracy: dispersed 150 s spin-downs from "
                       "5-35 rpm to the 1 rpm coast (a sun pulse a minute), no dissipation "
                       "(the simulator's sink is stated at 3 deg, not scaled with the spin: it "
                       "diverges below 35 rpm even at 0.1 W), eclipse exit 0-60 s",
        "base": "nominal",
        "runs": 20,
        "seed": 13,
        "set": {"duration_s": 150.0, "dissipation.power_w": 0.0},
        "dispersions": {
            "initial.spin_rpm": {"dist": "uniform", "lo": 5.0, "hi": 35.0},
            "initial.nutation_deg": {"dist": "uniform", "lo": 1.0, "hi": 5.0},
            "initial.nutation_phase_deg": {"dist": "uniform", "lo": -180.0, "hi": 180.0},
            "actuators.axial_thrust_error": _THRUST_10PCT,
            "actuators.spin_thrust_error": _THRUST_10PCT,
            "spacecraft.cm_offset_m": _CM_2CM,
            "sun.elevation_deg": {"dist": "uniform", "lo": -30.0, "hi": 30.0},
            "sun.eclipse_exit_s": {"dist": "uniform", "lo": 0.0, "hi": 60.0},
            "sensors.acc_misalignment_mrad": {"dist": "normal", "mean": 12.0, "sd": 2.0,
                                              "lo": 7.0, "hi": 17.0},
        },
    },
}


def describe_specs() -> list[tuple[str, str]]:
    """(name, description) of each built-in campaign."""
    return [(name, spec["description"]) for name, spec in BUILTIN_SPECS.items()]
