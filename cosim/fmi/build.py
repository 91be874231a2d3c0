"""Build the project's FMUs: the pythonfmu units, and the native C ones on the C layer.

``build_fmus(out_dir)`` writes PlanarArm.fmu, PlanarArmLinear.fmu, PolePlacementController.fmu and
DigitalPolePlacementController.fmu. Each bundles, as pythonfmu project files, the packages
``plant_fmu`` and ``controller_fmu`` and the shared slave modules of ``fmu_src`` (the slaves' base
``armcosim_fmi_support`` with the modules it uses, ``armcosim_arm_common``, ``armcosim_controller_common``). The build is
deterministic: the model description carries no date and a GUID derived from its content and the
bundled sources, and the archive is rewritten with sorted entries, fixed timestamps and no byte code.
No network access.

:func:`build_native_fmus` writes PlanarArmC.fmu, and :func:`write_discrete_controller_fmu` a sampled-data
controller in delta form (DigitalPolePlacementControllerC), each from its variable table in ``fmu_src``
and its model file in ``fmu_src/c`` with :func:`cosim.fmi.native_fmu.write_native_fmu`.
"""

from __future__ import annotations

import contextlib
import logging
import math
import numbers
import re
import sys
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import NamedTuple

import numpy as np

from pythonfmu import FmuBuilder

from fmu_src import armcosim_arm_variables
from fmu_src import armcosim_controller_variables as controller_variables
from fmu_src import armcosim_model_description as description_writer
from fmu_src import discrete_controller_variables as controller_table
from fmu_src.discrete_controller_variables import ReadOnlyValue

from .archive import write_zip_entries
from .native_fmu import NativeFmuError, write_native_fmu

__all__ = [
    "FMU_NAMES",
    "NATIVE_FMU_NAMES",
    "build_fmus",
    "build_native_fmus",
    "DEFAULT_MODEL_IDENTIFIER",
    "C_SOURCE_NAME",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "InvalidControllerDataError",
    "ReadOnlyValue",
    "parameter_names",
    "write_discrete_controller_fmu",
    "CONTINUOUS_MODEL_IDENTIFIER",
    "DESIGN_ARM_FIELDS",
    "write_pole_placement_controller_fmu",
]

# the installed (or checked-out) top level that holds plant_fmu, controller_fmu and fmu_src
_REPO = Path(__file__).resolve().parents[2]
_FMU_SRC = _REPO / "fmu_src"

#: FMU name -> (slave script, shared modules of fmu_src it needs besides the support module).
_FMUS = {
    "PlanarArm": ("planar_arm.py", ("armcosim_arm_common.py", "armcosim_arm_variables.py")),
    "PlanarArmLinear": ("planar_arm_linear.py", ("armcosim_arm_common.py", "armcosim_arm_variables.py")),
    "PolePlacementController": ("pole_placement_controller.py", ("armcosim_controller_common.py",
                                                                  "armcosim_controller_variables.py")),
    "DigitalPolePlacementController": ("digital_pole_placement_controller.py", ("armcosim_controller_common.py",
                                                                                "armcosim_controller_variables.py")),
}
FMU_NAMES = tuple(_FMUS)

#: Bundled into every FMU: the slaves' lifecycle, the model-description writer, the FMU-state checks,
#: the pythonfmu 0.7.0 workarounds and the check of the bundled sources.
_SUPPORT = ("armcosim_fmi_support.py", "armcosim_model_description.py", "armcosim_fmu_state.py",
            "armcosim_pythonfmu_workarounds.py", "armcosim_bundle.py")
_PACKAGES = ("plant_fmu", "controller_fmu")
# Top-level module names the build imports (pythonfmu imports the script to read its interface).
_OUR_MODULES = tuple(Path(s).stem for s, _ in _FMUS.values()) + tuple(
    {Path(m).stem for _, shared in _FMUS.values() for m in shared}) + tuple(Path(m).stem for m in _SUPPORT)

logger = logging.getLogger(__name__)


@contextlib.contextmanager
def _isolated_imports():
    """pythonfmu's builder puts the script folder on sys.path and imports the script as a top-level
    module; undo both so that FMUs instantiated later in this process import their bundled copies."""
    saved_path = list(sys.path)
    saved_modules = {name: sys.modules.pop(name) for name in _OUR_MODULES if name in sys.modules}
    try:
        yield
    finally:
        sys.path[:] = saved_path
        for name in _OUR_MODULES:
            sys.modules.pop(name, None)
        sys.modules.update(saved_modules)


def _wanted(path: str) -> bool:
    parts = path.split("/")
    return not ("__pycache__" in parts or path.endswith((".pyc", ".pyo")))


def _rewrite_deterministically(source: Path, target: Path) -> None:
    with zipfile.ZipFile(source) as archive:
        entries = [(info.filename, archive.read(info)) for info in archive.infolist()
                   if not info.is_dir() and _wanted(info.filename)]
    write_zip_entries(entries, target)


def build_fmus(out_dir, which=None):
    """Build the co-simulation FMUs.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Output folder (created if missing); existing FMUs of the same names are overwritten.
    which : iterable of str, optional
        Subset of :data:`FMU_NAMES` (default: all).

    Returns
    -------
    dict of str -> pathlib.Path
        FMU name -> path of the written ``.fmu``.

    Raises
    ------
    ValueError
        For unknown FMU names (all listed, with the allowed ones).
    """
    names = FMU_NAMES if which is None else tuple(which)
    unknown = [n for n in names if n not in _FMUS]
    if unknown:
        raise ValueError(f"unknown FMU name(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(FMU_NAMES)}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    built = {}
    with tempfile.TemporaryDirectory(prefix="armcosim_build_") as staging:
        staging = Path(staging)
        for name in names:
            script, shared = _FMUS[name]
            project_files = [_REPO / p for p in _PACKAGES] + [_FMU_SRC / m for m in _SUPPORT] + [_FMU_SRC / s for s in shared]
            raw = staging / f"{name}.fmu"
            with _isolated_imports():
                FmuBuilder.build_FMU(_FMU_SRC / script, dest=raw, project_files=project_files)
            target = out_dir / f"{name}.fmu"
            _rewrite_deterministically(raw, target)
            built[name] = target
            logger.info("built %s", target)
    return built


#: The exact discretisation of a polynomial input hold (and the input history), shared by the native
#: models that integrate a linear system exactly.
EXACT_HOLD_SOURCES = ("exact_hold.c", "exact_hold.h")
#: The arm's parameter rule its variable table cannot say (the payload bound), shared by the native arms.
ARM_PARAMETER_SOURCES = ("arm_parameters.h",)

#: The native C FMUs of the arm: name -> (model file in fmu_src/c, its variable table and texts).
_NATIVE_FMUS = {
    "PlanarArmC": dict(
        model_source="planar_arm.c",
        model_sources=ARM_PARAMETER_SOURCES,
        variables=armcosim_arm_variables.planar_arm_c_variables,
        description=armcosim_arm_variables.PLANAR_ARM_C_DESCRIPTION,
        log_categories=armcosim_arm_variables.PLANAR_ARM_C_LOG_CATEGORIES,
        default_experiment=armcosim_arm_variables.DEFAULT_EXPERIMENT,
        model_exchange=True,
        number_of_states=len(armcosim_arm_variables.ARM_STATES),
        number_of_event_indicators=4,
        model_constants=armcosim_arm_variables.PLANAR_ARM_C_CONSTANTS,
    ),
    "PlanarArmLinearC": dict(
        model_source="planar_arm_linear.c",
        model_sources=ARM_PARAMETER_SOURCES + EXACT_HOLD_SOURCES,
        variables=armcosim_arm_variables.plant_variables,
        description=(
            "Two-link planar arm with stepper drives linearised at its initial angles (Doustmohammadi 1991, "
            "Eqs. II.3.6-II.3.12), native C: PlanarArmLinear's variables, parameters and equations, "
            "integrated exactly per communication step for the held or extrapolated input "
            "(input_extrapolation_order). Bad values return fmi2Error with a logged message."),
        log_categories=armcosim_arm_variables.PLANAR_ARM_C_LOG_CATEGORIES[:2],
        default_experiment=armcosim_arm_variables.DEFAULT_EXPERIMENT,
        model_constants=armcosim_arm_variables.PLANAR_ARM_C_CONSTANTS,
    ),
}
NATIVE_FMU_NAMES = tuple(_NATIVE_FMUS)


def build_native_fmus(out_dir, platforms=None, compiler=None, which=None, object_cache=None):
    """Build the native C FMUs (PlanarArmC: Co-Simulation and Model Exchange; PlanarArmLinearC) with the C layer.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Output folder (created if missing); existing FMUs of the same names are overwritten.
    platforms : sequence of str or str, optional
        Binaries to build, some of :data:`cosim.fmi.native_fmu.PLATFORMS` (default all).
    compiler : str, optional
        The system C compiler for this machine's platform (default ``$CC``, ``cc``, ...; Zig's without one).
    which : iterable of str, optional
        Some of :data:`NATIVE_FMU_NAMES` (default all).
    object_cache : path-like, optional
        Where compiled objects are kept between builds (:func:`cosim.fmi.native_fmu.write_native_fmu`).

    Returns
    -------
    dict of str -> pathlib.Path
        FMU name -> path of the written ``.fmu``.

    Raises
    ------
    ValueError
        For unknown FMU names.
    cosim.fmi.native_fmu.NativeFmuError, CompilerNotFoundError, CompilationError
        From the build.
    """
    names = NATIVE_FMU_NAMES if which is None else tuple(which)
    unknown = [n for n in names if n not in _NATIVE_FMUS]
    if unknown:
        raise ValueError(f"unknown native FMU name(s) {', '.join(map(repr, unknown))}; allowed: "
                         f"{', '.join(NATIVE_FMU_NAMES)}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    built = {}
    for name in names:
        spec = _NATIVE_FMUS[name]
        options = dict(spec)
        options["variables"] = options["variables"]()
        built[name] = write_native_fmu(out_dir / f"{name}.fmu", model_identifier=name, platforms=platforms,
                                       compiler=compiler, object_cache=object_cache, **options)
        logger.info("built %s", built[name])
    return built


# ---------------------------------------------------------------------------------- the native controller

DEFAULT_MODEL_IDENTIFIER = "DigitalPolePlacementControllerC"
#: The controller's model file (package data of ``fmu_src``, under ``c/``).
C_SOURCE_NAME = "discrete_controller.c"
INPUT_NAMES = controller_table.INPUT_NAMES
OUTPUT_NAMES = controller_table.OUTPUT_NAMES
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_STRUCTURED_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+(,[0-9]+)*\])?\Z")


class InvalidControllerDataError(NativeFmuError):
    """A matrix, the sample period, theta_eq, the identifier or an information value is not acceptable."""


def parameter_names(ns):
    """The design constants' names in value-reference order (from 6); see
    :func:`fmu_src.discrete_controller_variables.parameter_names`.

    Examples
    --------
    >>> parameter_names(2)[:4]
    ['theta1_eq', 'theta2_eq', 'sample_period', 'A[1,1]']
    """
    return controller_table.parameter_names(ns)


class _Design(NamedTuple):
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    S0: np.ndarray
    T: float
    theta_eq: tuple
    information: tuple  # ((name, ReadOnlyValue), ...)

    @property
    def ns(self):
        return self.A.shape[0]

    def parameter_values(self):
        return [self.theta_eq[0], self.theta_eq[1], self.T] + [
            float(x) for M in (self.A, self.B, self.C, self.S0) for x in M.ravel()
        ]


def _matrix(name, value, problems):
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        problems.append(f"{name} must be a 2-D array of real numbers, got {type(value).__name__} ({error})")
        return None
    if array.ndim != 2:
        problems.append(f"{name} must be a 2-D array, got shape {array.shape}")
        return None
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        i, j = bad[0]
        problems.append(
            f"{name} must be finite, got {float(array[i, j])!r} at {name}[{i + 1},{j + 1}] "
            f"({len(bad)} non-finite entr{'y' if len(bad) == 1 else 'ies'})"
        )
        return None
    return array


def _real(name, value, problems):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        problems.append(f"{name} must be a real number, got {value!r}")
        return None
    value = float(value)
    if not math.isfinite(value):
        problems.append(f"{name} must be finite, got {value!r}")
        return None
    return value


def _validate(A, B, C, S0, sample_period, theta_eq, model_identifier, information):
    problems = []
    A_ = _matrix("A", A, problems)
    B_ = _matrix("B", B, problems)
    C_ = _matrix("C", C, problems)
    S0_ = _matrix("S0", S0, problems)
    ns = None
    if A_ is not None:
        if A_.shape[0] != A_.shape[1] or A_.shape[0] < 1:
            problems.append(f"A must be square, ns x ns with ns >= 1, got shape {A_.shape}")
        else:
            ns = A_.shape[0]
    if ns is None and C_ is not None and C_.shape[1] >= 1:
        ns = C_.shape[1]
    if ns is not None:
        for name, M, shape in (("B", B_, (ns, 4)), ("C", C_, (2, ns)), ("S0", S0_, (ns, 4))):
            if M is not None and M.shape != shape:
                problems.append(f"{name} must have shape {shape} (ns = {ns}), got {M.shape}")
    T = _real("sample_period", sample_period, problems)
    if T is not None and not T > 0.0:
        problems.append(f"sample_period must be > 0 s, got {T!r}")
    theta = None
    try:
        items = list(theta_eq)
    except TypeError:
        items = None
    if items is None or len(items) != 2:
        problems.append(f"theta_eq must be two angles (theta1_eq, theta2_eq) [rad], got {theta_eq!r}")
    else:
        t1 = _real("theta_eq[0]", items[0], problems)
        t2 = _real("theta_eq[1]", items[1], problems)
        if t1 is not None and t2 is not None:
            theta = (t1, t2)
    if not (isinstance(model_identifier, str) and _IDENTIFIER.match(model_identifier)):
        problems.append(
            f"model_identifier must be a C identifier (letters, digits, _; not starting with a digit), "
            f"got {model_identifier!r}"
        )
    info = []
    taken = set(INPUT_NAMES + OUTPUT_NAMES) | set(parameter_names(ns or 1)) | {"A", "B", "C", "S0"}
    for name, entry in (information or {}).items():
        if not (isinstance(name, str) and _STRUCTURED_NAME.match(name)):
            problems.append(f"information name {name!r} must be an identifier, optionally with [i,j] indices")
            continue
        if name in taken or re.match(r"(A|B|C|S0)\[", name):
            problems.append(f"information name {name!r} is taken by a variable of the controller")
            continue
        taken.add(name)
        if not isinstance(entry, ReadOnlyValue):
            entry = ReadOnlyValue(entry)
        value = _real(f"information[{name!r}]", entry.value, problems)
        if entry.unit is not None and entry.unit not in description_writer.UNITS:
            problems.append(f"information[{name!r}]: unit {entry.unit!r} is not one of "
                            f"{sorted(description_writer.UNITS)}")
            continue
        if value is not None:
            info.append((name, ReadOnlyValue(value, entry.unit, str(entry.description))))
    if problems:
        raise InvalidControllerDataError(problems)
    return _Design(A_, B_, C_, S0_, T, theta, tuple(info))


def _format_poles(poles):
    parts = []
    for p in poles:
        p = complex(p)
        parts.append(repr(p.real) if p.imag == 0 else repr(p).strip("()"))
    return ", ".join(parts)


def _default_description(design, poles):
    text = (
        f"Sampled-data controller in delta form with {design.ns} states, sample period T = {design.T!r} s: "
        f"s(k+1) = s(k) + T (A s(k) + B e(k)), u = C s, s(0) = S0 e(0), "
        f"e = [{', '.join(controller_table.E_LABELS)}]"
    )
    if poles is not None:
        text += f"; design poles: {_format_poles(poles)}"
    return text


def write_discrete_controller_fmu(
    path,
    A,
    B,
    C,
    S0,
    sample_period,
    theta_eq,
    model_identifier=DEFAULT_MODEL_IDENTIFIER,
    description=None,
    poles=None,
    information: Mapping[str, object] | None = None,
    default_stop_time=1.0,
    compiler=None,
    platforms=None,
    object_cache=None,
):
    """Write a native FMI 2.0 co-simulation FMU of ``s(k+1) = s(k) + T (A s(k) + B e(k))``, ``u = C s``.

    The design (theta_eq, T, A, B, C, S0) is frozen into the FMU as constants: readable, and refused
    by fmi2SetReal with fmi2Error naming the design's value (fmu_src.discrete_controller_variables).

    Parameters
    ----------
    path : path-like
        The ``.fmu`` to write (its folder must exist; an existing file is replaced).
    A : array_like, shape (ns, ns)
        [1/s]; the delta-form state matrix.
    B : array_like, shape (ns, 4)
        Columns for ``e = [y1 - theta1_eq, y2 - theta2_eq, v1 - theta1_eq, v2 - theta2_eq]``.
    C : array_like, shape (2, ns)
        ``u = C s`` [V].
    S0 : array_like, shape (ns, 4)
        Initial state ``s_0 = S0 e_0`` (e_0 from the inputs in initialization mode).
    sample_period : float
        T > 0 [s]; also the DefaultExperiment's stepSize.
    theta_eq : sequence of two floats
        (theta1_eq, theta2_eq) [rad]; also the inputs' start values (so that e starts at 0).
    model_identifier : str
        C identifier: the library's name and the modelName.
    description : str, optional
        The model description's ``description`` attribute, verbatim. Default: the difference
        equation, ns, T and (if given) ``poles``.
    poles : sequence of complex, optional
        The design's poles, for the default description.
    information : mapping of str to float or ReadOnlyValue, optional
        Extra read-only values (``calculatedParameter``, variability ``fixed``) appended after S0,
        e.g. ``{"pole1_re": ReadOnlyValue(-3.2, "1/s", "closed-loop pole 1, real part")}``.
    default_stop_time : float
        The DefaultExperiment's stopTime [s].
    compiler : str or sequence of str, optional
        The system C compiler (default: ``$CC``, ``cc``, ``gcc``, ``clang``).
    platforms : sequence of str, optional
        Some of :data:`PLATFORMS` (default all three).
    object_cache : path-like, optional
        Where compiled objects are kept between builds (:func:`cosim.fmi.native_fmu.write_native_fmu`).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InvalidControllerDataError
        Wrong shapes, non-finite entries, ``sample_period <= 0``, bad identifier or information
        (every problem found, each naming its parameter).
    CompilerNotFoundError
        No C compiler.
    CompilationError
        The compiler failed (its output included).

    Examples
    --------
    >>> import pathlib, tempfile, zipfile, numpy as np
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     fmu = write_discrete_controller_fmu(pathlib.Path(folder) / "C.fmu", -10 * np.eye(2), np.ones((2, 4)),
    ...                                         np.eye(2), np.zeros((2, 4)), 1e-3, (0.5, 0.0), platforms=["linux64"])
    ...     names = zipfile.ZipFile(fmu).namelist()
    >>> names  # doctest: +NORMALIZE_WHITESPACE
    ['binaries/linux64/DigitalPolePlacementControllerC.so', 'modelDescription.xml',
     'sources/discrete_controller.c', 'sources/fmi2_functions.c', 'sources/model.h', 'sources/model_config.h',
     'sources/model_config_values.c']
    """
    problems = []
    stop = _real("default_stop_time", default_stop_time, problems)
    if stop is not None and not stop > 0.0:
        problems.append(f"default_stop_time must be > 0 s, got {stop!r}")
    if description is not None and not isinstance(description, str):
        problems.append(f"description must be a string, got {type(description).__name__}")
    if poles is not None:
        try:
            poles = [complex(p) for p in poles]
        except (TypeError, ValueError):
            problems.append(f"poles must be a sequence of complex numbers, got {poles!r}")
        else:
            if not all(math.isfinite(p.real) and math.isfinite(p.imag) for p in poles):
                problems.append(f"poles must be finite, got {_format_poles(poles)}")
    try:
        design = _validate(A, B, C, S0, sample_period, theta_eq, model_identifier, information)
    except InvalidControllerDataError as error:
        raise InvalidControllerDataError(error.problems + problems) from None
    if problems:
        raise InvalidControllerDataError(problems)
    if description is None:
        description = _default_description(design, poles)
    variables = controller_table.discrete_controller_variables(design.ns, design.theta_eq, design.parameter_values(),
                                                               design.information)
    return write_native_fmu(
        path, model_identifier=model_identifier, model_source=C_SOURCE_NAME, variables=variables,
        description=description, log_categories=controller_table.LOG_CATEGORIES,
        default_experiment=(0.0, stop, design.T), platforms=platforms, compiler=compiler, object_cache=object_cache,
    )


# ---------------------------------------------------------------------------------- the native continuous controller

CONTINUOUS_MODEL_IDENTIFIER = "PolePlacementControllerC"
#: The arm constants a controller design uses (the controllers' parameters, fmu_src's variable table).
DESIGN_ARM_FIELDS = controller_variables.DESIGN_ARM_FIELDS
#: The continuous controller's model file and its helpers (package data of ``fmu_src``, under ``c/``).
CONTINUOUS_C_SOURCES = ("pole_placement_controller.c",) + EXACT_HOLD_SOURCES


def write_pole_placement_controller_fmu(path, design_values, calculated_values, realisation, description,
                                        default_experiment=(0.0, 6.0, 2.5e-4), compiler=None, platforms=None,
                                        object_cache=None):
    """Write PolePlacementControllerC: the continuous compensator in C, its design frozen.

    Parameters
    ----------
    path : path-like
        The ``.fmu`` to write (its folder must exist; an existing file is replaced).
    design_values, calculated_values, realisation
        As :func:`fmu_src.armcosim_controller_variables.pole_placement_controller_c_variables`: the
        design's parameters (constants of the FMU), G, the sigmas and |Q| (read-only values), and the
        realisation ``Ac``, ``Bc``, ``U`` the C equations run.
    description : str
    default_experiment : (start, stop, step)
    compiler, platforms, object_cache
        As :func:`cosim.fmi.native_fmu.write_native_fmu`.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    InvalidControllerDataError
        A value or matrix that is not finite, or of the wrong shape (every problem named).
    cosim.fmi.native_fmu.NativeFmuError, CompilerNotFoundError, CompilationError
        From the build.
    """
    problems = []
    for name, value in {**design_values, **calculated_values}.items():
        _real(name, value, problems)
    matrices = {name: _matrix(name, realisation.get(name), problems) for name, _, _, _ in
                controller_variables.REALISATION_NAMES}
    if problems:
        raise InvalidControllerDataError(problems)
    try:
        variables = controller_variables.pole_placement_controller_c_variables(design_values, calculated_values,
                                                                               matrices)
    except (KeyError, ValueError) as error:
        raise InvalidControllerDataError(f"the design does not fit PolePlacementControllerC's table: {error}") from None
    return write_native_fmu(
        path, model_identifier=CONTINUOUS_MODEL_IDENTIFIER, model_source=CONTINUOUS_C_SOURCES[0],
        model_sources=CONTINUOUS_C_SOURCES[1:], model_hooks=("reading_reals", "inputs_set"), variables=variables,
        description=description, log_categories=controller_table.LOG_CATEGORIES[:2],
        default_experiment=default_experiment, platforms=platforms, compiler=compiler, object_cache=object_cache,
    )
