"""What the two controller FMUs (PolePlacementController, DigitalPolePlacementController) share:
the interface v1, v2, y1, y2 -> u1, u2 and the design parameters (equilibrium, the thesis' poles
and observer roots, kv, the arm constants the design uses; their variables are
``armcosim_controller_variables``'), and their validation.

Bundled as the top-level module ``armcosim_controller_common`` into both controller FMUs.
"""
from armcosim_controller_variables import (  # noqa: F401 - the shared variables, for the slave scripts
    DESIGN_ARM_FIELDS,
    DESIGN_INPUTS,
    INPUTS,
    OBS_NAMES,
    POLE_NAMES,
    design_variables,
    gain_variables,
    interface_variables,
)
from plant_fmu.parameters import ArmParameters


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
