"""A native C FMU (FMI 2.0 co-simulation) of a generic sampled-data controller.

:func:`write_discrete_controller_fmu` freezes a difference equation in delta form into an FMU that
runs without Python: the C source ``fmu_src/c/discrete_controller.c`` (generic) and a generated
header ``discrete_controller_data.h`` (the design's numbers) are compiled with the system C compiler
into ``binaries/<platform>/<modelIdentifier>.so`` and carried, too, under ``sources/`` (listed in the
model description's ``SourceFiles``) so that any importer can compile them for its own platform
(``python -m fmpy compile X.fmu``).

The controller, with sample period T and sample instants ``t0 + j T`` (t0 from
``fmi2SetupExperiment``)::

    e_k     = [y1 - theta1_eq, y2 - theta2_eq, v1 - theta1_eq, v2 - theta2_eq]
    s_(k+1) = s_k + T (A s_k + B e_k)          u = C s (held between sample instants)
    s_0     = S0 e_0                           (from the inputs in initialization mode)

Communication steps must be T or T/k (k = 1 .. 10^6) and must not cross a sample instant; the first
doStep of a period samples e (the inputs set at the period's start), the doStep that ends the period
applies the update and sets u. Anything else -- and NaN or inf on any input or parameter, calls in
the wrong state -- returns fmi2Error with a message through the logger (category
``logStatusError``).

How the design is frozen
------------------------
Every number (theta_eq, T, A, B, C, S0 and the caller's read-only information values) is printed with
``repr`` (the shortest decimal string that reads back to the same double; C compilers round decimal
literals correctly) into the generated header and, identically, into the start values of the
model description: both reproduce the caller's doubles to the last bit. The entries are also
parameters (causality ``parameter``, variability ``fixed``, named ``A[i,j]``, ``B[i,j]``, ``C[i,j]``,
``S0[i,j]`` with 1-based indices, naming convention ``structured``) that any tool can read and that
``fmi2SetReal`` may change before ``fmi2ExitInitializationMode``.

Value references: ``v1, v2, y1, y2`` = 0..3, ``u1, u2`` = 4, 5, ``theta1_eq, theta2_eq,
sample_period`` = 6..8, then A, B, C, S0 row by row, then the information values in the order given.

The build is deterministic: the GUID is a hash of the sources and of the model description, the zip
entries are sorted with fixed timestamps and permissions, and the library is compiled in a temporary
folder under relative names (same inputs and compiler -> same ``.fmu`` bytes).
"""
from __future__ import annotations

import hashlib
import math
import numbers
import os
import platform
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import NamedTuple
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from importlib.metadata import PackageNotFoundError, version

import fmpy
import numpy as np

import fmu_src
from cosim.errors import InputError

from .archive import write_zip_entries

__all__ = [
    "DEFAULT_MODEL_IDENTIFIER",
    "C_SOURCE_NAME",
    "DATA_HEADER_NAME",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "COMPILE_FLAGS",
    "NativeFmuError",
    "InvalidControllerDataError",
    "CompilerNotFoundError",
    "CompilationError",
    "UnsupportedPlatformError",
    "ReadOnlyValue",
    "c_source_path",
    "parameter_names",
    "find_c_compiler",
    "write_discrete_controller_fmu",
]

DEFAULT_MODEL_IDENTIFIER = "DigitalPolePlacementControllerC"
#: The generic C source (package data of ``fmu_src``), copied into the FMU's ``sources/``.
C_SOURCE_NAME = "discrete_controller.c"
#: The generated header with the frozen design, also under ``sources/``.
DATA_HEADER_NAME = "discrete_controller_data.h"
INPUT_NAMES = ("v1", "v2", "y1", "y2")
OUTPUT_NAMES = ("u1", "u2")
#: Flags of the shared library (plus ``-I`` for the FMI 2.0 headers that fmpy ships and ``-lm``).
COMPILE_FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-s")

#: Entries of e, in the order of the columns of B and S0.
_E_LABELS = ("y1 - theta1_eq", "y2 - theta2_eq", "v1 - theta1_eq", "v2 - theta2_eq")
_RAD_TO_DEG = 180.0 / math.pi
#: name -> (SI base-unit exponents, [(display unit, factor)]) for the units a variable may carry.
_UNITS = {
    "rad": ({"rad": 1}, [("deg", _RAD_TO_DEG)]),
    "rad/s": ({"rad": 1, "s": -1}, [("deg/s", _RAD_TO_DEG)]),
    "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, []),
    "s": ({"s": 1}, [("ms", 1000.0)]),
    "1/s": ({"s": -1}, []),
    "Hz": ({"s": -1}, []),
    "V/rad": ({"kg": 1, "m": 2, "s": -3, "A": -1, "rad": -1}, []),
}
_BASE_UNIT_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_LOG_CATEGORIES = (
    ("logStatusError", "fmi2Error: a refused call (bad value, bad step, call in the wrong state); always on"),
    ("logStatusDiscard", "fmi2Discard: status information that is not available"),
    ("logEvents", "sampling of e and updates of s and u at the sample instants"),
)
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_STRUCTURED_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+(,[0-9]+)*\])?\Z")
_GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"
_MAX_SUBSTEPS = 1000000


class NativeFmuError(InputError):
    """Bad input to the native FMU builder; ``problems`` lists every problem (each names its parameter)."""


class InvalidControllerDataError(NativeFmuError):
    """A matrix, the sample period, theta_eq, the identifier or an information value is not acceptable."""


class CompilerNotFoundError(RuntimeError):
    """No C compiler was found (or the one asked for does not exist)."""


class CompilationError(RuntimeError):
    """The C compiler failed; ``command`` and ``output`` say how and why."""

    def __init__(self, command, output):
        self.command = list(command)
        self.output = output
        super().__init__(f"compiling the FMU failed: {shlex.join(self.command)}\n{output}")


class UnsupportedPlatformError(RuntimeError):
    """This builder compiles for Linux and macOS only (the FMU's sources/ compile anywhere)."""


class ReadOnlyValue(NamedTuple):
    """An extra read-only value in the FMU (a ``calculatedParameter`` that tools can read)."""

    value: float
    unit: str | None = None
    description: str = ""


def c_source_path() -> Path:
    """The generic C source that every FMU of this module carries (``fmu_src/c/discrete_controller.c``)."""
    return Path(fmu_src.__file__).resolve().parent / "c" / C_SOURCE_NAME


def parameter_names(ns):
    """Names of the parameters in value-reference order (from 6): theta_eq, T, A, B, C, S0 entries.

    Parameters
    ----------
    ns : int
        Number of controller states.

    Returns
    -------
    list of str
        ``["theta1_eq", "theta2_eq", "sample_period", "A[1,1]", ..., "S0[ns,4]"]``.
    """
    names = ["theta1_eq", "theta2_eq", "sample_period"]
    for matrix, rows, cols in (("A", ns, ns), ("B", ns, 4), ("C", 2, ns), ("S0", ns, 4)):
        names += [f"{matrix}[{i + 1},{j + 1}]" for i in range(rows) for j in range(cols)]
    return names


def find_c_compiler(compiler=None):
    """The command of the C compiler to use, as a list.

    Parameters
    ----------
    compiler : str or sequence of str, optional
        A command (``"gcc"``, ``"/usr/bin/clang"``, ``["ccache", "gcc"]``); default: ``$CC``, then
        ``cc``, ``gcc``, ``clang`` on PATH.

    Raises
    ------
    CompilerNotFoundError
        Nothing usable was found.
    """
    if compiler is not None:
        command = shlex.split(compiler) if isinstance(compiler, str) else [str(c) for c in compiler]
        if not command or shutil.which(command[0]) is None:
            raise CompilerNotFoundError(
                f"compiler {compiler!r} was not found: pass the name or path of a C compiler (gcc, clang, cc)"
            )
        return command
    from_env = os.environ.get("CC", "").strip()
    if from_env:
        command = shlex.split(from_env)
        if shutil.which(command[0]) is not None:
            return command
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name) is not None:
            return [name]
    raise CompilerNotFoundError(
        "no C compiler found (looked for $CC, cc, gcc, clang on PATH): install one "
        "(e.g. `apt-get install gcc`) or pass compiler='/path/to/cc'"
    )


# ---------------------------------------------------------------------------------- validation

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
        if entry.unit is not None and entry.unit not in _UNITS:
            problems.append(f"information[{name!r}]: unit {entry.unit!r} is not one of {sorted(_UNITS)}")
            continue
        if value is not None:
            info.append((name, ReadOnlyValue(value, entry.unit, str(entry.description))))
    if problems:
        raise InvalidControllerDataError(problems)
    return _Design(A_, B_, C_, S0_, T, theta, tuple(info))


# ---------------------------------------------------------------------------------- generated text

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
        f"e = [y1 - theta1_eq, y2 - theta2_eq, v1 - theta1_eq, v2 - theta2_eq]"
    )
    if poles is not None:
        text += f"; design poles: {_format_poles(poles)}"
    return text


def _data_header(design, guid, model_identifier):
    ns = design.ns
    values = design.parameter_values()
    lines = [
        f"/* {DATA_HEADER_NAME} -- the frozen design of {model_identifier}.",
        " * Generated by cosim.fmi.native_fmu (planar-arm-cosim); do not edit.",
        " * Numbers are Python repr()s: they read back to the same doubles. */",
        "#ifndef DISCRETE_CONTROLLER_DATA_H",
        "#define DISCRETE_CONTROLLER_DATA_H",
        "",
        f'#define DC_GUID "{guid}"',
        f"#define DC_NS {ns}",
        f"#define DC_NP {len(values)}",
        f"#define DC_N_INFO {len(design.information)}",
        "",
        "/* theta1_eq, theta2_eq [rad], sample_period [s], then A, B, C, S0 row by row */",
        "static const double DC_PARAMETER_START[DC_NP] = {",
    ]
    lines.append(f"    /* theta_eq, sample_period */ {values[0]!r}, {values[1]!r}, {values[2]!r},")
    offset = 3
    for matrix, rows, cols in (("A", ns, ns), ("B", ns, 4), ("C", 2, ns), ("S0", ns, 4)):
        for i in range(rows):
            row = ", ".join(repr(v) for v in values[offset: offset + cols])
            lines.append(f"    /* {matrix}[{i + 1},1..{cols}] */ {row},")
            offset += cols
    lines.append("};")
    lines.append("")
    if design.information:
        lines.append("static const double DC_INFO[DC_N_INFO] = {")
        lines += [f"    /* {name} */ {entry.value!r}," for name, entry in design.information]
        lines.append("};")
        lines.append("static const char *const DC_INFO_NAMES[DC_N_INFO] = {")
        lines += [f'    "{name}",' for name, _ in design.information]
        lines.append("};")
    else:
        lines.append("static const double DC_INFO[1] = {0.0}; /* no information values */")
        lines.append('static const char *const DC_INFO_NAMES[1] = {""};')
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def _package_version():
    try:
        return version("planar-arm-cosim")
    except PackageNotFoundError:
        return "unknown"


def _model_description(design, guid, model_identifier, description, default_stop_time):
    ns = design.ns
    root = Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": model_identifier,
            "guid": guid,
            "description": description,
            "author": "planar-arm-cosim",
            "version": _package_version(),
            "generationTool": "planar-arm-cosim cosim.fmi.native_fmu (native C, FMI 2.0 co-simulation)",
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": "0",
        },
    )
    cs = SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": model_identifier,
            "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false",
            "maxOutputDerivativeOrder": "0",
            "canRunAsynchronuously": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "true",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "false",
        },
    )
    SubElement(SubElement(cs, "SourceFiles"), "File", {"name": C_SOURCE_NAME})

    units = ["rad", "s", "V"] + [e.unit for _, e in design.information if e.unit is not None]
    unit_definitions = SubElement(root, "UnitDefinitions")
    for name in sorted(set(units)):
        exponents, display_units = _UNITS[name]
        unit = SubElement(unit_definitions, "Unit", {"name": name})
        SubElement(unit, "BaseUnit", {b: str(exponents[b]) for b in _BASE_UNIT_ORDER if b in exponents})
        for display, factor in display_units:
            SubElement(unit, "DisplayUnit", {"name": display, "factor": repr(factor)})
    categories = SubElement(root, "LogCategories")
    for name, text in _LOG_CATEGORIES:
        SubElement(categories, "Category", {"name": name, "description": text})
    SubElement(
        root,
        "DefaultExperiment",
        {"startTime": "0.0", "stopTime": repr(float(default_stop_time)), "stepSize": repr(design.T)},
    )

    variables = SubElement(root, "ModelVariables")
    index = {}

    def add(name, causality, variability, text, start=None, unit=None, initial=None):
        attributes = {"name": name, "valueReference": str(len(index)), "description": text,
                      "causality": causality, "variability": variability}
        if initial is not None:
            attributes["initial"] = initial
        element = SubElement(variables, "ScalarVariable", attributes)
        real = {}
        if unit is not None:
            real["unit"] = unit
            if unit == "rad":
                real["displayUnit"] = "deg"
        if start is not None:
            real["start"] = repr(float(start))
        SubElement(element, "Real", real)
        index[name] = len(index) + 1

    theta1, theta2 = design.theta_eq
    for name, start, text in (
        ("v1", theta1, "commanded angle of joint 1"),
        ("v2", theta2, "commanded angle of joint 2"),
        ("y1", theta1, "measured angle of joint 1"),
        ("y2", theta2, "measured angle of joint 2"),
    ):
        add(name, "input", "continuous", f"{text} (absolute; sampled at the sample instants)", start, "rad")
    for name in OUTPUT_NAMES:
        add(name, "output", "discrete", f"drive voltage {name[1]}: u = C s, held between sample instants",
            unit="V", initial="calculated")
    values = design.parameter_values()
    add("theta1_eq", "parameter", "fixed", "design equilibrium of joint 1 (subtracted from v1, y1)",
        values[0], "rad", "exact")
    add("theta2_eq", "parameter", "fixed", "design equilibrium of joint 2 (subtracted from v2, y2)",
        values[1], "rad", "exact")
    add("sample_period", "parameter", "fixed", "sample period T; communication steps T or T/k", values[2],
        "s", "exact")
    offset = 3
    texts = {
        "A": lambda i, j: f"A[{i},{j}] of s(k+1) = s(k) + T (A s(k) + B e(k)) [1/s]",
        "B": lambda i, j: f"B[{i},{j}]: s{i} per second and unit of e{j} = {_E_LABELS[j - 1]}",
        "C": lambda i, j: f"C[{i},{j}] of u = C s: u{i} per unit of s{j} [V]",
        "S0": lambda i, j: f"S0[{i},{j}] of s(0) = S0 e(0): s{i} per unit of e{j} = {_E_LABELS[j - 1]}",
    }
    for matrix, rows, cols in (("A", ns, ns), ("B", ns, 4), ("C", 2, ns), ("S0", ns, 4)):
        for i in range(rows):
            for j in range(cols):
                add(f"{matrix}[{i + 1},{j + 1}]", "parameter", "fixed", texts[matrix](i + 1, j + 1),
                    values[offset], None, "exact")
                offset += 1
    for name, entry in design.information:
        add(name, "calculatedParameter", "fixed", entry.description or f"{name} (read-only)",
            unit=entry.unit, initial="calculated")

    structure = SubElement(root, "ModelStructure")
    outputs = SubElement(structure, "Outputs")
    for name in OUTPUT_NAMES:
        SubElement(outputs, "Unknown", {"index": str(index[name]), "dependencies": ""})
    initial = SubElement(structure, "InitialUnknowns")
    # in initialization mode u = C S0 e(inputs, theta_eq)
    knowns = list(INPUT_NAMES) + ["theta1_eq", "theta2_eq"]
    knowns += [n for n in index if n.startswith(("C[", "S0["))]
    dependencies = " ".join(str(i) for i in sorted(index[n] for n in knowns))
    for name in OUTPUT_NAMES:
        SubElement(initial, "Unknown", {"index": str(index[name]), "dependencies": dependencies})
    for name, _ in design.information:
        SubElement(initial, "Unknown", {"index": str(index[name]), "dependencies": ""})
    indent(root, "  ")
    return tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _guid(source, header, xml):
    digest = hashlib.sha256()
    for part in (source, header, xml):
        digest.update(len(part).to_bytes(8, "little"))
        digest.update(part)
    return f"{{{uuid.uuid5(uuid.NAMESPACE_URL, 'urn:planar-arm-cosim:native-fmu:' + digest.hexdigest())}}}"


# ---------------------------------------------------------------------------------- build

def _fmi_include_dir():
    return Path(fmpy.__file__).resolve().parent / "c-code"


def _binary_folder():
    """(FMI 2.0 platform folder, library suffix) of this machine."""
    machine = platform.machine().lower()
    bits = "64" if sys.maxsize > 2**32 else "32"
    if sys.platform.startswith("linux"):
        return f"linux{bits}", ".so"
    if sys.platform == "darwin":
        return f"darwin{bits}", ".dylib"
    raise UnsupportedPlatformError(
        f"building the binary on {sys.platform} ({machine}) is not supported by this builder; "
        "the FMU's sources/ compile with `python -m fmpy compile`"
    )


def _compile(command, source, header, model_identifier, suffix):
    include = _fmi_include_dir()
    with tempfile.TemporaryDirectory(prefix="armcosim_native_fmu_") as tmp:
        tmp = Path(tmp)
        (tmp / C_SOURCE_NAME).write_bytes(source)
        (tmp / DATA_HEADER_NAME).write_bytes(header)
        library = model_identifier + suffix
        full = list(command) + list(COMPILE_FLAGS) + [
            f"-ffile-prefix-map={tmp}=.",
            "-I.",
            f"-I{include}",
            "-o",
            library,
            C_SOURCE_NAME,
            "-lm",
        ]
        try:
            result = subprocess.run(full, cwd=tmp, capture_output=True, text=True, check=False)
        except OSError as error:
            raise CompilerNotFoundError(f"could not run the C compiler {command[0]!r}: {error}") from error
        if result.returncode != 0 or not (tmp / library).is_file():
            raise CompilationError(full, result.stdout + result.stderr)
        return (tmp / library).read_bytes()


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
):
    """Write a native FMI 2.0 co-simulation FMU of ``s(k+1) = s(k) + T (A s(k) + B e(k))``, ``u = C s``.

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
        C compiler command (default: ``$CC``, ``cc``, ``gcc``, ``clang``).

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
    UnsupportedPlatformError
        Not Linux or macOS.

    Examples
    --------
    >>> import pathlib, tempfile, zipfile, numpy as np
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     fmu = write_discrete_controller_fmu(pathlib.Path(folder) / "C.fmu", -10 * np.eye(2), np.ones((2, 4)),
    ...                                         np.eye(2), np.zeros((2, 4)), 1e-3, (0.5, 0.0))
    ...     names = zipfile.ZipFile(fmu).namelist()
    >>> names  # doctest: +NORMALIZE_WHITESPACE
    ['binaries/linux64/DigitalPolePlacementControllerC.so', 'modelDescription.xml',
     'sources/discrete_controller.c', 'sources/discrete_controller_data.h']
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
    command = find_c_compiler(compiler)
    folder, suffix = _binary_folder()
    if description is None:
        description = _default_description(design, poles)

    source = c_source_path().read_bytes()
    header = _data_header(design, _GUID_PLACEHOLDER, model_identifier).encode("utf-8")
    xml = _model_description(design, _GUID_PLACEHOLDER, model_identifier, description, stop)
    guid = _guid(source, header, xml)
    header = _data_header(design, guid, model_identifier).encode("utf-8")
    xml = _model_description(design, guid, model_identifier, description, stop)
    library = _compile(command, source, header, model_identifier, suffix)
    entries = [
        ("modelDescription.xml", xml),
        (f"sources/{C_SOURCE_NAME}", source),
        (f"sources/{DATA_HEADER_NAME}", header),
        (f"binaries/{folder}/{model_identifier}{suffix}", library),
    ]
    return write_zip_entries(entries, path)
