"""The variable tables of the continuous controller's FMUs: PolePlacementController (pythonfmu) and
PolePlacementControllerC (native C, its design frozen), and the pieces both controllers share.

Bundled as the top-level module ``armcosim_controller_variables`` into the pythonfmu controller FMUs,
and imported as ``fmu_src.armcosim_controller_variables`` by ``cosim.fmi.build`` for the native FMU:
one table, so that PolePlacementControllerC has PolePlacementController's variables, value references,
units and extrapolation settings exactly. In the native FMU the design's parameters (``theta1_eq``,
``theta2_eq``, the poles, the roots of |Q|, ``kv``, the arm constants) are *constants* with the values
the design was made for (the C equations run that design: setting one returns fmi2Error), ``g11`` ..
``q3`` are the design's values, and the realisation the C code runs (``Ac``, ``Bc``, ``U``) follows the
last of PolePlacementController's variables.

Examples
--------
>>> [v.name for v in pole_placement_controller_variables()][:8]
['v1', 'v2', 'y1', 'y2', 'u1', 'u2', 'theta1_eq', 'theta2_eq']
"""
from __future__ import annotations

import numpy as np

try:  # bundled into the pythonfmu FMUs as a top-level module
    import armcosim_model_description as md
except ImportError:  # imported from the package (cosim.fmi.build)
    from fmu_src import armcosim_model_description as md

from controller_fmu.manipulator import THESIS_OBSERVER_POLES, THESIS_POLES
from plant_fmu.parameters import PARAMETER_INFO, ArmParameters

__all__ = ["DESIGN_ARM_FIELDS", "POLE_NAMES", "OBS_NAMES", "DESIGN_INPUTS", "INPUTS", "interface_variables",
           "design_variables", "gain_variables", "pole_placement_controller_variables",
           "pole_placement_controller_c_variables", "REALISATION_NAMES"]

DESIGN_ARM_FIELDS = ("m1", "m2", "I1", "I2", "lc1", "lc2", "l1", "kf", "ktau")
POLE_NAMES = tuple(f"p{i}_{part}" for i in range(1, 7) for part in ("re", "im"))
OBS_NAMES = tuple(f"obs{i}" for i in range(1, 5))
DESIGN_INPUTS = ("theta2_eq",) + POLE_NAMES + OBS_NAMES + ("kv",) + DESIGN_ARM_FIELDS
INPUTS = ("v1", "v2", "y1", "y2")
_DEFAULT_ARM = ArmParameters()
#: The realisation frozen into PolePlacementControllerC: (name, rows, columns, description of an entry).
REALISATION_NAMES = (
    ("Ac", 4, 4, "Ac[{i},{j}] of xc' = Ac xc + Bc [u; y - theta_eq], the realisation of Q^-1(s)[K(s) u + H(s) y] "
                 "[1/s]"),
    ("Bc", 4, 4, "Bc[{i},{j}]: column {j} of [u1, u2, y1 - theta1_eq, y2 - theta2_eq] into xc' (row {i})"),
    ("U", 2, 8, "U[{i},{j}] of u = U [xc; y - theta_eq; v - theta_eq] (Fig. I.2 solved for u)"),
)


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


def _sigma_text(k):
    # Eq. IV.2.10: C1 sigma0..3, C2 4..7, C3 8..12, C4 13..17, C5 18..21, C6 22..25, C7 26..30, C8 31..35
    for j, (first, last, path) in enumerate(
        (
            (0, 3, "u1 -> u1"), (4, 7, "u2 -> u1"), (8, 12, "y1 -> u1"), (13, 17, "y2 -> u1"),
            (18, 21, "u2 -> u2"), (22, 25, "u1 -> u2"), (26, 30, "y2 -> u2"), (31, 35, "y1 -> u2"),
        ),
        start=1,
    ):
        if first <= k <= last:
            return (f"coefficient of s^{k - first} in the numerator of C{j}(s) (path {path}) over "
                    f"|Q(s)| (Eq. IV.2.10)")
    raise ValueError(k)


def pole_placement_controller_variables():
    """PolePlacementController's variables, value references 0, 1, ... in this order: the interface,
    the design's parameters, the two extrapolation settings, then G, the sigmas and |Q|'s coefficients."""
    law = "u = G (v - theta_eq) + Q^-1(s)[K(s) u + H(s) y] (Eq. IV.2.5)"
    design_inputs = DESIGN_INPUTS + ("design_order",)
    variables = interface_variables(law, depends_on=INPUTS,
                                    initial_depends_on=INPUTS + ("theta1_eq",) + design_inputs)
    variables += design_variables()
    variables.append(md.integer_parameter(
        "design_order", 6,
        "the arm model the compensator is designed on: 6 the linearisation (Ch. IV's decoupled design, "
        "poles p1..p6); 4 the linearisation without its fast elastic mode (controller_fmu.reduced_order: "
        "poles p1, p2, p4, p5, the real p3, p6 placed at infinity; obs1..obs4 as for 6)",
        min=4, max=6))
    variables.append(md.integer_parameter(
        "input_extrapolation_order", 0,
        "how y1, y2 are applied over a communication step: 0 held, 1 linear, 2 quadratic extrapolation "
        "through the last 2 or 3 communication points",
        min=0, max=2))
    variables.append(md.integer_parameter(
        "u_path_extrapolation_order", 0,
        "what the K(s)u path assumes the plant does with u over a step: 0 held, 1 linear, 2 quadratic "
        "extrapolation of this FMU's own outputs; must equal the plant's input_extrapolation_order",
        min=0, max=2))
    variables += gain_variables(design_inputs)
    for k in range(36):
        variables.append(md.calculated_parameter(f"sigma{k}", None, f"sigma{k}: " + _sigma_text(k),
                                                 initial_depends_on=design_inputs))
    for k in range(4):
        variables.append(md.calculated_parameter(
            f"q{k}", None, f"coefficient of s^{k} in |Q(s)| = s^4 + q3 s^3 + q2 s^2 + q1 s + q0 (Eq. IV.1.11)",
            initial_depends_on=OBS_NAMES))
    return variables


def pole_placement_controller_c_variables(design_values, calculated_values, realisation):
    """PolePlacementControllerC's variables: PolePlacementController's with the design frozen.

    Parameters
    ----------
    design_values : mapping of str to float
        A value for every design parameter (``theta1_eq`` .. ``ktau``): they become constants.
    calculated_values : mapping of str to float
        ``g11`` .. ``q3``: the design's values (calculated parameters whose value the C header holds).
    realisation : mapping of str to numpy.ndarray
        ``Ac`` (4, 4), ``Bc`` (4, 4), ``U`` (2, 8): appended as constants ``Ac[1,1]`` ... row by row.

    Returns
    -------
    list of armcosim_model_description.Var
    """
    table = []
    for var in pole_placement_controller_variables():
        if var.name == "design_order":  # the frozen design is Ch. IV's: 6 only (another value is refused)
            table.append(md.integer_parameter(var.name, 6, var.description + "; frozen into this FMU's design at 6",
                                              min=6, max=6))
            continue
        if var.causality == "parameter" and var.type == "Real":
            table.append(md.real_constant(var.name, design_values[var.name], var.unit,
                                          var.description + "; frozen into this FMU's design"))
        elif var.causality == "calculatedParameter":
            table.append(md.calculated_parameter(var.name, var.unit, var.description, value=calculated_values[var.name]))
        elif var.causality == "output":
            # the design is constant: u depends at initialisation on the inputs only
            table.append(md.real_output(var.name, var.unit, var.description, depends_on=var.depends_on,
                                        initial_depends_on=INPUTS))
        else:
            table.append(var)
    for name, rows, cols, text in REALISATION_NAMES:
        matrix = np.asarray(realisation[name], dtype=float)
        if matrix.shape != (rows, cols):
            raise ValueError(f"realisation {name} must have shape ({rows}, {cols}); got {matrix.shape}")
        for i in range(rows):
            for j in range(cols):
                table.append(md.real_constant(f"{name}[{i + 1},{j + 1}]", matrix[i, j], None,
                                              text.format(i=i + 1, j=j + 1)))
    return table
