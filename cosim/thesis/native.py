"""The arm's controllers frozen into native C FMUs: ``armcosim export-c``, and the study's designs.

:func:`export_c_controller` designs the controller now, in Python (:func:`controller_fmu.digital_design`
at the equilibrium and sample period asked for), and writes it with
:func:`cosim.fmi.build.write_discrete_controller_fmu` as ``DigitalPolePlacementControllerC.fmu``:
the difference equation's matrices, theta_eq and T fixed in it, the design's poles and sample period
in its description and as read-only values. It needs no Python at run time, and it behaves as
DigitalPolePlacementController.fmu with the same parameters does.

:func:`continuous_controller_fmu` and :func:`digital_controller_fmu` give the native controller of one
design for the study's loops: built once per distinct design into a folder (the run's FMU folder) and
found there again by content (a hash of the design's numbers and of the C sources), so that a study
builds each design once and a changed design or source is never taken for an old one.
"""
import functools
import hashlib
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from controller_fmu import THESIS_OBSERVER_POLES, THESIS_POLES, digital_design, manipulator_design
from controller_fmu.digital import METHODS
from cosim.fmi.build import (
    C_SOURCE_NAME,
    CONTINUOUS_C_SOURCES,
    CONTINUOUS_MODEL_IDENTIFIER,
    DEFAULT_MODEL_IDENTIFIER,
    DESIGN_ARM_FIELDS,
    ReadOnlyValue,
    build_native_fmus,
    write_discrete_controller_fmu,
    write_pole_placement_controller_fmu,
)
from cosim.fmi.native_fmu import (
    LAYER_SOURCES,
    CompilationError,
    CompilerNotFoundError,
    c_source_path,
    check_platforms,
)
from plant_fmu.parameters import TABLE_II_1

__all__ = ["export_c_controller", "continuous_controller_fmu", "digital_controller_fmu", "this_platform",
           "build_study_units"]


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
                        platforms=None, object_cache=None):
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
    object_cache : path-like, optional
        Where compiled objects are kept between builds (:func:`cosim.fmi.native_fmu.write_native_fmu`).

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
        object_cache=object_cache,
    )


def this_platform():
    """The FMI platform folder of this machine (``linux64``, ``win64``, ``darwin64``), as a 1-tuple."""
    name = {"linux": "linux64", "darwin": "darwin64", "win32": "win64"}.get(sys.platform.rstrip("0123456789"))
    return check_platforms([name or "linux64"])


def _sources_digest(names):
    digest = hashlib.sha256()
    for name in sorted(set(LAYER_SOURCES) | set(names)):
        digest.update(name.encode() + b"\0" + c_source_path(name).read_bytes())
    return digest.hexdigest()


def _cached(folder, stem, key_data, sources, write):
    """``folder/<stem>-<hash>.fmu`` for the design ``key_data``, written by ``write(path)`` if missing."""
    key = hashlib.sha256(json.dumps([key_data, _sources_digest(sources)], sort_keys=True).encode()).hexdigest()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{stem}-{key[:16]}.fmu"
    if not path.exists():
        partial = path.with_name(f"{path.name}.{os.getpid()}.partial")
        write(partial)
        os.replace(partial, path)  # whole or not at all, also when two processes build the same design
    return path


def _floats(values):
    return [float(v) for v in np.ravel(values)]


@functools.lru_cache(maxsize=64)
def _thesis_arm_design(theta2_eq, poles, observer_poles, kv):
    """:func:`controller_fmu.manipulator_design` of Table II.1's arm, kept: a study asks for the FMU of
    each design once per loop (to find it), and the design is what takes the time."""
    return manipulator_design(theta2_eq, poles=list(poles), observer_poles=list(observer_poles), kv=kv)


def continuous_controller_fmu(folder, theta_eq, poles=THESIS_POLES, observer_poles=THESIS_OBSERVER_POLES, kv=None,
                              params=None, platforms=None):
    """PolePlacementControllerC for the design at ``theta_eq`` [rad]: built into ``folder`` once, then reused.

    The design is :func:`controller_fmu.manipulator_design` (the thesis' continuous compensator),
    computed now and frozen into the FMU: its parameters are constants, G, the sigmas and |Q| read-only
    values, the realisation (``Ac``, ``Bc``, ``U``) what the C equations run. Its inputs, outputs and
    extrapolation settings are PolePlacementController's, and it steps as that unit does
    (``tests/cosim/thesis/test_native.py``).

    Returns
    -------
    pathlib.Path
        ``folder/PolePlacementControllerC-<hash of the design and the sources>.fmu``.
    """
    if params is None:  # the thesis' arm: one design per equilibrium and poles in this process
        design = _thesis_arm_design(float(theta_eq[1]), tuple(complex(p) for p in poles),
                                    tuple(complex(p) for p in observer_poles), kv)
    else:
        design = manipulator_design(theta_eq[1], poles=poles, observer_poles=observer_poles, params=params, kv=kv)
    Ac, Bc, _, _ = (np.asarray(m, dtype=float) for m in design.compensator.state_space())
    U = np.hstack(design.compensator.output_law())
    values = {"theta1_eq": float(theta_eq[0]), "theta2_eq": float(theta_eq[1])}
    for k, pole in enumerate(np.asarray(poles, dtype=complex), start=1):
        values[f"p{k}_re"], values[f"p{k}_im"] = float(pole.real), float(pole.imag)
    for k, root in enumerate(np.asarray(observer_poles, dtype=complex).real, start=1):
        values[f"obs{k}"] = float(root)
    values["kv"] = float(design.kv)
    arm = params if params is not None else TABLE_II_1
    values.update({name: float(getattr(arm, name)) for name in DESIGN_ARM_FIELDS})
    calculated = {f"g{i + 1}{j + 1}": float(design.G[i, j]) for i in range(2) for j in range(2)}
    calculated.update({f"sigma{k}": float(v) for k, v in enumerate(design.sigma)})
    calculated.update({f"q{k}": float(v) for k, v in enumerate(design.q)})
    realisation = {"Ac": Ac, "Bc": Bc, "U": U}
    platforms = this_platform() if platforms is None else check_platforms(platforms)
    poles_text = ", ".join(f"{complex(p).real:g}{complex(p).imag:+g}j" for p in poles)
    description = (
        "Wolovich pole-placement compensator with state estimation for the planar arm (Doustmohammadi 1991, "
        f"Ch. III-IV), native C: the design at theta_eq = ({math.degrees(theta_eq[0]):g}, "
        f"{math.degrees(theta_eq[1]):g}) deg, closed-loop poles {poles_text}, frozen (its parameters are "
        "constants), integrated exactly per communication step. PolePlacementController's inputs, outputs and "
        "extrapolation settings: with PlanarArm or PlanarArmLinear set input_extrapolation_order = 2 in both FMUs "
        "and u_path_extrapolation_order = 2 here."
    )
    key = {"model": CONTINUOUS_MODEL_IDENTIFIER, "values": values, "calculated": calculated,
           "realisation": {name: _floats(m) for name, m in realisation.items()}, "platforms": list(platforms)}
    return _cached(folder, CONTINUOUS_MODEL_IDENTIFIER, key, CONTINUOUS_C_SOURCES, lambda path:
                   write_pole_placement_controller_fmu(path, values, calculated, realisation, description,
                                                       platforms=platforms, object_cache=Path(folder) / ".objects"))


def digital_controller_fmu(folder, theta_eq, sample_period, method="delta", poles=THESIS_POLES,
                           observer_poles=THESIS_OBSERVER_POLES, platforms=None):
    """DigitalPolePlacementControllerC for one design (:func:`export_c_controller`), built into ``folder``
    once and found there again by content.

    Returns
    -------
    pathlib.Path
        ``folder/DigitalPolePlacementControllerC-<hash of the design and the sources>.fmu``.
    """
    platforms = this_platform() if platforms is None else check_platforms(platforms)
    key = {"model": DEFAULT_MODEL_IDENTIFIER, "theta_eq": _floats(theta_eq), "T": float(sample_period),
           "method": method, "poles": [[complex(p).real, complex(p).imag] for p in poles],
           "observer": _floats(np.asarray(observer_poles, dtype=complex).real), "platforms": list(platforms)}

    def write(path):
        built = export_c_controller(path.parent / (path.name + ".d"), theta_eq, sample_period, poles=poles,
                                    observer_poles=observer_poles, method=method, platforms=platforms,
                                    object_cache=Path(folder) / ".objects")
        os.replace(built, path)
        os.rmdir(built.parent)

    return _cached(folder, DEFAULT_MODEL_IDENTIFIER, key, (C_SOURCE_NAME,), write)


def build_study_units(fmu_dir):
    """Build the native arms (PlanarArmC, PlanarArmLinearC) into ``fmu_dir`` for this machine's platform.

    Returns
    -------
    str or None
        None when they are built; else why not (no C compiler and no Zig, or a compiler that failed),
        in a few words, for the one line that says the study runs on the pythonfmu units instead.
    """
    try:
        build_native_fmus(fmu_dir, platforms=this_platform(), object_cache=Path(fmu_dir) / "designs" / ".objects")
    except CompilerNotFoundError:  # neither the system's compiler nor Zig's (what _compile tries, in order)
        return ("no C compiler found ($CC, cc, gcc, clang on PATH) and no Zig (the ziglang package); "
                "install one of them for the native units")
    except (CompilationError, OSError) as error:
        return f"the C compiler failed: {str(error).splitlines()[0][:200]}"
    return None
