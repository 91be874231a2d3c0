"""What the two controller FMUs (PolePlacementController, DigitalPolePlacementController) share:
the interface v1, v2, y1, y2 -> u1, u2 and the design parameters (equilibrium, the thesis' poles
and observer roots, kv, the arm constants the design uses), and their validation.

Bundled as the top-level module ``armcosim_controller_common`` into both controller FMUs.
"""
import numpy as np

import armcosim_model_description as md
from controller_fmu.manipulator import THESIS_OBSERVER_POLES, THESIS_POLES
from plant_fmu.parameters import PARAMETER_INFO, ArmParameters

DESIGN_ARM_FIELDS = ("m1", "m2", "I1", "I2", "lc1", "lc2", "l1", "kf", "ktau")
POLE_NAMES = tuple(f"p{i}_{part}" for i in range(1, 7) for part in ("re", "im"))
OBS_NAMES = tuple(f"obs{i}" for i in range(1, 5))
DESIGN_INPUTS = ("theta2_eq",) + POLE_NAMES + OBS_NAMES + ("kv",) + DESIGN_ARM_FIELDS
INPUTS = ("v1", "v2", "y1", "y2")
_DEFAULT_ARM = ArmParameters()


def interface_variables(u_description, depends_on, initial_depends_on):
    """Inputs v1, v2, y1, y2 [rad] and outputs u1, u2 [V] (value references 0..5)."""
    return [
        md.real_input("v1", "rad", "commanded angle of link 1 (absolute)"),
        md.real_input("v2", "rad", "commanded angle of link 2 relative to link 1 (absolute)"),
        md.real_input("y1", "rad", "measured angle of link 1 (absolute), the plant's theta1"),
        md.real_input("y2", "rad", "measured angle of link 2 (absolute), the plant's theta2"),
        md.real_output("u1", "V", f"drive 1 voltage, {u_description}", depends_on=depends_on,
                        initial_depends_on=initial_depends_on),
        md.real_output("u2", "V", f"drive 2 voltage, {u_description}", depends_on=depends_on,
                        initial_depends_on=initial_depends_on),
    ]


def design_variables():
    """The parameters of the design: theta1_eq, theta2_eq, the poles, the observer roots, kv, the arm."""
    variables = [
        md.real_parameter("theta1_eq", 0.0, "rad", "angle of link 1 at the design equilibrium"),
        md.real_parameter("theta2_eq", 0.0, "rad",
                           "angle of link 2 (relative) at the design equilibrium; the arm is linearised there"),
    ]
    for i, pole in enumerate((complex(p) for p in THESIS_POLES), start=1):
        joint = 1 if i <= 3 else 2
        variables.append(md.real_parameter(
            f"p{i}_re", pole.real, "1/s",
            f"real part of closed-loop pole p_d{i} (a root of w{joint}(s), Eq. IV.1.3)"))
        variables.append(md.real_parameter(
            f"p{i}_im", pole.imag, "1/s",
            f"imaginary part of closed-loop pole p_d{i} (a root of w{joint}(s), Eq. IV.1.3)"))
    for i, root in enumerate(THESIS_OBSERVER_POLES, start=1):
        variables.append(md.real_parameter(
            f"obs{i}", float(np.real(root)), "1/s", f"root {i} of |Q(s)| (Eq. IV.1.11), the observer's dynamics"))
    variables.append(md.real_parameter("kv", _DEFAULT_ARM.kv, "rad/(V.s)",
                                        "drive constant used by the design (Fig. II.1)"))
    for name in DESIGN_ARM_FIELDS:
        unit, text = PARAMETER_INFO[name]
        variables.append(md.real_parameter(name, getattr(_DEFAULT_ARM, name), unit, text))
    return variables


def gain_variables(design_inputs=DESIGN_INPUTS):
    """g11..g22, the command gain G of the design, as calculated parameters (depending on ``design_inputs``)."""
    return [
        md.calculated_parameter(f"g{i}{j}", "V/rad", f"element ({i},{j}) of the input gain G (Eq. IV.1.10)",
                                 initial_depends_on=design_inputs)
        for i, j in ((1, 1), (1, 2), (2, 1), (2, 2))
    ]


def write_gains(val, vr, G):
    """Set g11..g22 (:func:`gain_variables`) to the design's G."""
    for i in range(2):
        for j in range(2):
            val[vr[f"g{i + 1}{j + 1}"]] = float(G[i, j])


def pole_problems(p):
    """Problems of the pole parameters, each naming its FMU variables."""
    problems = []
    for group, joint in (((1, 2, 3), 1), ((4, 5, 6), 2)):
        poles = {i: complex(p[f"p{i}_re"], p[f"p{i}_im"]) for i in group}
        for i, pole in poles.items():
            if not pole.real < 0.0:
                problems.append(
                    f"p{i}_re must be < 0 (pole p_d{i} = {pole.real:g}{pole.imag:+g}j must lie in the "
                    f"left half plane), got {pole.real!r}")
        remaining = list(poles.items())
        while remaining:
            i, pole = remaining.pop(0)
            tolerance = 1e-9 * max(1.0, abs(pole))
            if abs(pole.imag) <= tolerance:
                continue
            match = [k for k, (_, other) in enumerate(remaining) if abs(other - pole.conjugate()) <= tolerance]
            if match:
                remaining.pop(match[0])
            else:
                names = ", ".join(f"p{g}" for g in group)
                problems.append(
                    f"p{i}_im: pole p_d{i} = {pole.real:g}{pole.imag:+g}j has no complex-conjugate partner "
                    f"among {names} (w{joint}(s) of Eq. IV.1.3 must have real coefficients)")
    for name in OBS_NAMES:
        if not p[name] < 0.0:
            problems.append(f"{name} must be < 0 (a root of |Q(s)| in the left half plane), got {p[name]!r}")
    return problems



def design_arguments(p, problems):
    """(poles, observer roots, ArmParameters) from the parameter values; problems appended."""
    problems.extend(pole_problems(p))
    try:
        params = ArmParameters(kv=p["kv"], **{name: p[name] for name in DESIGN_ARM_FIELDS})
    except ValueError as error:
        problems.extend(getattr(error, "problems", [str(error)]))
        params = None
    poles = [complex(p[f"p{i}_re"], p[f"p{i}_im"]) for i in range(1, 7)]
    observer = [p[name] for name in OBS_NAMES]
    return poles, observer, params
