"""The arm's digital controller frozen into a native C FMU (``armcosim export-c``).


:func:`export_c_controller` designs the controller now, in Python (:func:`controller_fmu.digital_design`
at the equilibrium and sample period asked for), and writes it with
:func:`cosim.fmi.build.write_discrete_controller_fmu` as ``DigitalPolePlacementControllerC.fmu``:
the difference equation's matrices, theta_eq and T fixed in it, the design's poles and sample period
in its description and as read-only values. It needs no Python at run time, and it behaves as
DigitalPolePlacementController.fmu with the same parameters does.
"""
from pathlib import Path

import numpy as np

from controller_fmu import THESIS_OBSERVER_POLES, THESIS_POLES, digital_design
from controller_fmu.digital import METHODS
from cosim.fmi.build import DEFAULT_MODEL_IDENTIFIER, ReadOnlyValue, write_discrete_controller_fmu

__all__ = ["export_c_controller"]


def _information(design, poles, observer_poles):
    info = {"design_method_code": ReadOnlyValue(float(METHODS.index(design.method)), None,
                                                "the design: 0 delta redesign, 1 ZOH emulation, 2 Tustin emulation")}
    for k, pole in enumerate(np.asarray(poles, dtype=complex), start=1):
        info[f"p{k}_re"] = ReadOnlyValue(float(pole.real), "1/s", f"closed-loop pole p_d{k} of the design, real part")
        info[f"p{k}_im"] = ReadOnlyValue(float(pole.imag), "1/s", f"closed-loop pole p_d{k}, imaginary part")
    for k, root in enumerate(np.asarray(observer_poles, dtype=complex).real, start=1):
        info[f"obs{k}"] = ReadOnlyValue(float(root), "1/s", f"root {k} of |Q(s)| of the design (s-plane)")
    for i in range(2):
        for j in range(2):
            info[f"g{i + 1}{j + 1}"] = ReadOnlyValue(float(design.G[i, j]), "V/rad", f"element ({i + 1},{j + 1}) of G")
    return info


def export_c_controller(out_dir, theta_eq, sample_period, poles=THESIS_POLES, observer_poles=THESIS_OBSERVER_POLES,
                        method="delta", params=None, stop_time=15.0, delay_observer_poles=(0.0, 0.0, 0.0, 0.0),
                        platforms=None):
    """Write ``out_dir/DigitalPolePlacementControllerC.fmu`` for a design at ``theta_eq``.

    Parameters
    ----------
    out_dir : path-like
        Created if missing.
    theta_eq : pair of float
        The design equilibrium [rad] (theta1_eq only offsets the angles; the design uses theta2_eq).
    sample_period : float
        T [s].
    poles, observer_poles, method, params, delay_observer_poles
        As :func:`controller_fmu.digital_design`.
    stop_time : float
        The FMU's DefaultExperiment stopTime [s].
    platforms : sequence of str, optional
        Binaries to build (:data:`cosim.fmi.native_fmu.PLATFORMS`; default all).

    Returns
    -------
    pathlib.Path
        The ``.fmu``.

    Raises
    ------
    controller_fmu.DesignError
        A pole set, sample period or method the design refuses (every problem named).
    cosim.fmi.native_fmu.NativeFmuError, CompilerNotFoundError, CompilationError
        From the build.
    """
    design = digital_design(theta_eq[1], sample_period, poles=poles, observer_poles=observer_poles, method=method,
                            params=params, delay_observer_poles=delay_observer_poles)
    poles_text = ", ".join(f"{complex(p).real:g}{complex(p).imag:+g}j" for p in poles)
    observer_text = ", ".join(f"{complex(p).real:g}" for p in observer_poles)
    if method == "delta":  # the redesign adds 4 roots of |Q(delta)| (Z1, Z2); the emulations none
        delay_text = ", ".join(f"{complex(p).real:g}{complex(p).imag:+g}j" if complex(p).imag else
                               f"{complex(p).real:g}" for p in delay_observer_poles)
        observer_text += f" and {len(delay_observer_poles)} delay observer poles at z = {delay_text}"
    description = (
        f"Digital pole-placement controller for the planar arm (Doustmohammadi 1991), native C: the "
        f"{method} design at theta_eq = ({np.degrees(theta_eq[0]):g}, {np.degrees(theta_eq[1]):g}) deg for the "
        f"sample period T = {sample_period:g} s, frozen (theta_eq, T and the matrices are constants); closed-loop "
        f"poles (s-plane) {poles_text}; roots of |Q| {observer_text}. Samples v, y every T, holds u; the "
        f"communication step must be T or T/k. Couple it with a plant that holds its inputs."
    )
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return write_discrete_controller_fmu(
        out_dir / f"{DEFAULT_MODEL_IDENTIFIER}.fmu", design.A, design.B, design.C, design.initial_state_map,
        sample_period, theta_eq, description=description, poles=list(poles),
        information=_information(design, poles, observer_poles), default_stop_time=stop_time, platforms=platforms,
    )
