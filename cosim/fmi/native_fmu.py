"""Native C FMUs (FMI 2.0, Co-Simulation and Model Exchange) from a variable table and a model file.

Every native FMU of the project is built the same way (:func:`write_native_fmu`): the FMI 2.0 layer
``fmi2_functions.c`` and the model interface ``model.h`` (package data of ``fmu_src``, once for all
models), the model's equations ``<model>.c``, and ``model_config.h``, generated from the FMU's variable
table (a sequence of ``armcosim_model_description.Var``) by :func:`config_header` -- the same table from
which ``armcosim_model_description.model_description`` writes ``modelDescription.xml``. So the value
references, storage slots, start values and bounds of the C code and of the XML cannot disagree.

Binaries: ``binaries/<platform>/<modelIdentifier><suffix>`` for each of :data:`PLATFORMS` asked for
(default all: ``linux64``, ``win64``, ``darwin64``): the system C compiler for this machine's platform
when there is one, else and for the others Zig's ``cc`` (the ``ziglang`` package, a C toolchain in a
wheel) as cross compiler; ``darwin64`` is a universal binary (x86_64 and arm64 slices). ``sources/``
carries everything an importer needs to compile its own (``python -m fmpy compile X.fmu``; the FMI
headers are the importer's). Numbers in the header are ``repr`` s (the shortest decimal that reads back
to the same double; C compilers round decimal literals correctly) and the code is compiled with
``-ffp-contract=off``, so the arithmetic is the same on every platform.

The build is deterministic but for the macOS library: the GUID is a hash of the sources, the header
and the model description, the zip entries are sorted with fixed timestamps and permissions, and each
library is compiled in a temporary folder under relative names (Zig's Mach-O linker writes a random
LC_UUID, so the darwin64 bytes differ between builds).

The models themselves are elsewhere: their C files in ``fmu_src/c``, their tables in ``fmu_src``, their
builders in ``cosim.fmi.build`` (PlanarArmC, the digital controller).
"""
from __future__ import annotations

import hashlib
import importlib.resources
import importlib.util
import math
import os
import re
import shlex
import shutil
import struct
import subprocess
import sys
import tempfile
import uuid
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import NamedTuple

import fmpy

from cosim.errors import InputError
from fmu_src import armcosim_model_description as description_writer

from .archive import write_zip_entries

__all__ = [
    "LAYER_SOURCES",
    "CONFIG_HEADER_NAME",
    "VALUES_SOURCE_NAME",
    "COMPILE_FLAGS",
    "PLATFORMS",
    "NativeFmuError",
    "CompilerNotFoundError",
    "CompilationError",
    "UnsupportedPlatformError",
    "MODEL_HOOKS",
    "c_source_path",
    "find_c_compiler",
    "zig_compiler",
    "config_header",
    "config_values",
    "check_platforms",
    "write_native_fmu",
    "universal_mach_o",
    "thin_mach_o_cpu",
]

#: The FMI 2.0 layer and the model interface, in every native FMU's ``sources/``.
LAYER_SOURCES = ("fmi2_functions.c", "model.h")
#: The generated header and values, also under ``sources/``.
CONFIG_HEADER_NAME = "model_config.h"
VALUES_SOURCE_NAME = "model_config_values.c"
#: Flags of every build (plus -fPIC and -s for ELF, the target for Zig, -I for fmpy's FMI 2.0 headers).
COMPILE_FLAGS = ("-std=c99", "-O2", "-shared", "-fvisibility=hidden", "-ffp-contract=off", "-Wall", "-Wextra")


class Platform(NamedTuple):
    """An FMI 2.0 platform folder: library suffix and Zig targets (several: one universal binary)."""

    suffix: str
    zig_targets: tuple
    native: bool  # this machine's: built with the system C compiler when there is one


def _this_platform():
    if sys.platform.startswith("linux"):
        return "linux64"
    if sys.platform == "darwin":
        return "darwin64"
    if sys.platform == "win32":
        return "win64"
    return None


#: The platforms a native FMU can carry, FMI 2.0 folder -> Platform.
PLATFORMS = {
    "linux64": Platform(".so", ("x86_64-linux-gnu.2.17",), _this_platform() == "linux64"),
    "win64": Platform(".dll", ("x86_64-windows-gnu",), _this_platform() == "win64"),
    "darwin64": Platform(".dylib", ("x86_64-macos.10.13", "aarch64-macos.11.0"), _this_platform() == "darwin64"),
}

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_ARRAY_ENTRY = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\[([0-9]+),([0-9]+)\]\Z")
_DERIVATIVE = re.compile(r"der\(([A-Za-z_][A-Za-z0-9_]*)\)\Z")
_GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"
_KINDS = {"input": 0, "parameter": 1, "output": 3, "calculatedParameter": 4, "local": 5}
_TYPES = {"Real": 0, "Integer": 1, "Boolean": 2}


class NativeFmuError(InputError):
    """Bad input to the native FMU builder; ``problems`` lists every problem (each names its parameter)."""


class CompilerNotFoundError(RuntimeError):
    """No C compiler was found (or the one asked for does not exist)."""


class CompilationError(RuntimeError):
    """The C compiler failed; ``command`` and ``output`` say how and why."""

    def __init__(self, command, output):
        self.command = list(command)
        self.output = output
        super().__init__(f"compiling the FMU failed: {shlex.join(self.command)}\n{output}")


class UnsupportedPlatformError(NativeFmuError):
    """A platform name that is not one of :data:`PLATFORMS`."""


def c_source_path(name) -> Path:
    """A C file of the package data (``fmu_src/c/<name>``), found with importlib.resources."""
    return Path(str(importlib.resources.files("fmu_src") / "c" / name))


def find_c_compiler(compiler=None):
    """The command of the system C compiler to use, as a list.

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


def zig_compiler():
    """``[python, -m, ziglang, cc]``: Zig's C compiler from the ``ziglang`` package.

    Raises
    ------
    CompilerNotFoundError
        ``ziglang`` is not installed.
    """
    if importlib.util.find_spec("ziglang") is None:
        raise CompilerNotFoundError(
            "cross-compiling needs Zig's C compiler: `pip install ziglang` (a dependency of planar-arm-cosim), "
            "or build only for this machine (platforms=['linux64'])"
        )
    return [sys.executable, "-m", "ziglang", "cc"]


def check_platforms(platforms):
    """The platform names as a tuple, checked against :data:`PLATFORMS`.

    Raises
    ------
    UnsupportedPlatformError
        An unknown name (all listed) or none at all.

    Examples
    --------
    >>> check_platforms("linux64,win64")
    ('linux64', 'win64')
    """
    if platforms is None:
        return tuple(PLATFORMS)
    if isinstance(platforms, str):
        platforms = [p.strip() for p in platforms.split(",") if p.strip()]
    names = tuple(dict.fromkeys(platforms))
    unknown = [p for p in names if p not in PLATFORMS]
    if unknown or not names:
        raise UnsupportedPlatformError(
            f"platforms must be some of {', '.join(PLATFORMS)}; got {', '.join(map(repr, unknown)) or 'none'}"
        )
    return names


# ---------------------------------------------------------------------------------- the C header

def _c_string(text):
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_number(value):
    value = float(value)
    if not math.isfinite(value):
        raise NativeFmuError(f"a number of the variable table is not finite: {value!r}")
    return repr(value)


#: The optional calls of the C layer into a model (model.h): name -> the macro that enables it.
MODEL_HOOKS = {"reading_reals": "MODEL_OBSERVES_READS", "inputs_set": "MODEL_OBSERVES_INPUTS"}


def config_header(variables, guid, model_identifier, time_scale, co_simulation=True, model_exchange=False,
                  number_of_states=0, number_of_event_indicators=0, model_constants=None, model_hooks=()):
    """``model_config.h`` for a variable table: the model's view and (under ``MODEL_CONFIG_TABLES``) the layer's.

    ``model_constants`` (name -> number) become ``#define MODEL_<name>``: numbers the model's equations
    share with the Python model (defined once there, written here). ``model_hooks`` (names of
    :data:`MODEL_HOOKS`) switch on the layer's optional calls into the model.

    For each variable ``VR_<name>`` (value reference) and ``R_<name>`` / ``I_<name>`` / ``B_<name>``
    (storage slot in the Real, Integer or Boolean values); ``der(x)`` becomes ``der_x``. Entries
    ``M[i,j]`` of a matrix are stored row by row: ``R_M`` is the slot of ``M[1,1]``, ``M_ROWS`` and
    ``M_COLS`` its size.

    Raises
    ------
    NativeFmuError
        A name that is no C identifier (nor ``der(x)`` or ``M[i,j]``), a matrix not complete and in
        row-major order, or a non-finite number.
    """
    counters = {"Real": 0, "Integer": 0, "Boolean": 0}
    defines, entries, problems = [], [], []
    starts = {"Real": [], "Integer": [], "Boolean": []}
    matrices = {}
    for vr, var in enumerate(variables):
        slot = counters[var.type]
        counters[var.type] += 1
        start = var.start if var.start is not None else (var.value if var.value is not None else 0)
        starts[var.type].append(start)
        prefix = {"Real": "R", "Integer": "I", "Boolean": "B"}[var.type]
        kind = 2 if var.variability == "constant" else _KINDS[var.causality]
        bounds, lower, upper = 0, 0.0, 0.0
        if var.bounds is not None and var.settable:
            if var.bounds.lower is not None:
                bounds |= 1 | (2 if var.bounds.lower_strict else 0)
                lower = var.bounds.lower
            if var.bounds.upper is not None:
                bounds |= 4 | (8 if var.bounds.upper_strict else 0)
                upper = var.bounds.upper
        entries.append(f"    {{{_c_string(var.name)}, {_c_string(var.unit or '')}, {_TYPES[var.type]}, {kind}, "
                       f"{bounds}, {slot}, {_c_number(lower)}, {_c_number(upper)}}},")
        array = _ARRAY_ENTRY.match(var.name)
        derivative = _DERIVATIVE.match(var.name)
        if array:
            matrices.setdefault(array.group(1), []).append((int(array.group(2)), int(array.group(3)), vr, slot,
                                                            prefix))
            continue
        if derivative:
            symbol = f"der_{derivative.group(1)}"
        elif _IDENTIFIER.match(var.name):
            symbol = var.name
        else:
            problems.append(f"variable {var.name!r}: not a C identifier, der(x) or M[i,j]")
            continue
        defines.append(f"#define VR_{symbol} {vr} /* {var.type} {var.causality}"
                       f"{' constant' if kind == 2 else ''}{' [' + var.unit + ']' if var.unit else ''} */")
        defines.append(f"#define {prefix}_{symbol} {slot}")
    for name, items in matrices.items():
        rows, cols = max(i for i, _, _, _, _ in items), max(j for _, j, _, _, _ in items)
        expected = [(i, j) for i in range(1, rows + 1) for j in range(1, cols + 1)]
        slots = [slot for _, _, _, slot, _ in items]
        if [(i, j) for i, j, _, _, _ in items] != expected or slots != list(range(slots[0], slots[0] + len(slots))):
            problems.append(f"matrix {name}: entries must be complete, row by row and adjacent")
            continue
        defines.append(f"#define VR_{name} {items[0][2]} /* {name}[1,1] */")
        defines.append(f"#define {items[0][4]}_{name} {slots[0]}")
        defines.append(f"#define {name}_ROWS {rows}")
        defines.append(f"#define {name}_COLS {cols}")
    for name, value in sorted((model_constants or {}).items()):
        if not _IDENTIFIER.match(name):
            problems.append(f"model constant {name!r}: not a C identifier")
            continue
        defines.append(f"#define MODEL_{name} {_c_number(value)}")
    unknown_hooks = [name for name in model_hooks if name not in MODEL_HOOKS]
    if unknown_hooks:
        problems.append(f"model_hooks must be some of {', '.join(MODEL_HOOKS)}; got {', '.join(unknown_hooks)}")
    if problems:
        raise NativeFmuError(problems)
    lines = [
        f"/* {CONFIG_HEADER_NAME} -- the variable table of {model_identifier}.",
        " * Generated by cosim.fmi.native_fmu (planar-arm-cosim) from the table that also wrote",
        " * modelDescription.xml; do not edit. Numbers are Python repr()s: they read back to the same doubles. */",
        "#ifndef MODEL_CONFIG_H",
        "#define MODEL_CONFIG_H",
        "",
        f"#define MODEL_IDENTIFIER_STRING {_c_string(model_identifier)}",
        f"/* the GUID and the start values are in {VALUES_SOURCE_NAME}: one compiled layer serves every FMU of",
        " * this table whatever its values (a design frozen into constants) */",
        "MODEL_INTERNAL extern const char MODEL_GUID[40];",
        f"#define MODEL_CO_SIMULATION {1 if co_simulation else 0}",
        f"#define MODEL_EXCHANGE {1 if model_exchange else 0}",
        f"#define NUMBER_OF_STATES {int(number_of_states)}",
        f"#define NUMBER_OF_EVENT_INDICATORS {int(number_of_event_indicators)}",
        "/* the time scale of the continuity check of fmi2DoStep: 1e-9 * max(|t|, this) */",
        "MODEL_INTERNAL extern const double MODEL_TIME_SCALE;",
        f"#define NUMBER_OF_VARIABLES {len(variables)}",
        f"#define NUMBER_OF_REALS {counters['Real']}",
        f"#define NUMBER_OF_INTEGERS {counters['Integer']}",
        f"#define NUMBER_OF_BOOLEANS {counters['Boolean']}",
        *[f"#define {macro} {1 if name in model_hooks else 0}" for name, macro in MODEL_HOOKS.items()],
        "",
        *defines,
        "",
        "#ifdef MODEL_CONFIG_TABLES",
        "/* name, unit, type, kind, bounds, slot, lower, upper (see model.h) */",
        "static const VariableInfo MODEL_VARIABLES[NUMBER_OF_VARIABLES] = {",
        *entries,
        "};",
    ]
    for type_name, c_type in (("Real", "double"), ("Integer", "int32_t"), ("Boolean", "int32_t")):
        lines.append(f"MODEL_INTERNAL extern const {c_type} {type_name.upper()}_START[{max(counters[type_name], 1)}];")
    lines += ["#endif", "", "#endif", ""]
    return "\n".join(lines)


def config_values(variables, guid, model_identifier, time_scale):
    """``model_config_values.c``: the GUID, the time scale of fmi2DoStep's continuity check and the start
    values of every variable (see :func:`config_header`)."""
    starts = {"Real": [], "Integer": [], "Boolean": []}
    names = {"Real": [], "Integer": [], "Boolean": []}
    for var in variables:
        starts[var.type].append(var.start if var.start is not None else (var.value if var.value is not None else 0))
        names[var.type].append(var.name)
    lines = [
        f"/* {VALUES_SOURCE_NAME} -- the GUID and start values of {model_identifier}.",
        " * Generated by cosim.fmi.native_fmu (planar-arm-cosim) from the FMU's variable table; do not edit. */",
        "#include \"model.h\"",
        "",
        f"const char MODEL_GUID[40] = {_c_string(guid)};",
        f"const double MODEL_TIME_SCALE = {_c_number(time_scale)};",
    ]
    for type_name, c_type, fmt in (("Real", "double", _c_number), ("Integer", "int32_t", lambda v: str(int(v))),
                                   ("Boolean", "int32_t", lambda v: "1" if v else "0")):
        values = starts[type_name]
        lines.append(f"const {c_type} {type_name.upper()}_START[{max(len(values), 1)}] = {{")
        lines += [f"    {fmt(v)}, /* {n} */" for v, n in zip(values, names[type_name])] or ["    0 /* none */"]
        lines.append("};")
    return "\n".join(lines + [""])


# ---------------------------------------------------------------------------------- compiling

def _fmi_include_dir():
    return Path(fmpy.__file__).resolve().parent / "c-code"


def _run(command, cwd):
    try:
        result = subprocess.run(command, cwd=cwd, capture_output=True, text=True, check=False)
    except OSError as error:
        raise CompilerNotFoundError(f"could not run the C compiler {command[0]!r}: {error}") from error
    return result


def _checked(full, result, path):
    if result.returncode != 0 or not path.is_file():
        raise CompilationError(full, result.stdout + result.stderr)
    if result.stderr.strip():  # the sources are warning-free under gcc and zig cc: a warning is a defect
        raise CompilationError(full, "warnings (the build treats them as errors):\n" + result.stderr)


def _compile_one(command, flags, sources, output, cwd, object_cache=None):
    """The library's bytes: compiled and linked in one command, or, with ``object_cache``, each C file
    compiled to an object (taken from the cache if built before from the same bytes and command), then
    linked. (One command is what makes Zig's PE libraries deterministic: linked from objects they carry
    a time stamp.)"""
    if object_cache is None:
        full = list(command) + list(COMPILE_FLAGS) + list(flags) + [
            f"-ffile-prefix-map={cwd}=.", "-I.", f"-I{_fmi_include_dir()}", "-o", output, *sources]
        _checked(full, _run(full, cwd), cwd / output)
        return (cwd / output).read_bytes()
    compile_flags = [f for f in COMPILE_FLAGS if f != "-shared"]
    headers = b"".join(path.name.encode() + path.read_bytes() for path in sorted(cwd.glob("*.h")))
    objects = []
    # the generated values differ in every FMU: compiled in the link command (one compiler run fewer)
    for source in [s for s in sources if s.endswith(".c") and s != VALUES_SOURCE_NAME]:
        full = list(command) + compile_flags + list(flags) + [
            f"-ffile-prefix-map={cwd}=.", "-I.", f"-I{_fmi_include_dir()}", "-c", "-o", f"{source}.o", source]
        cached = None
        if object_cache is not None:
            command_text = repr(full).replace(str(cwd), ".")  # the build folder is a fresh temporary one
            key = hashlib.sha256(command_text.encode() + (cwd / source).read_bytes() + headers).hexdigest()[:24]
            cached = Path(object_cache) / f"{Path(source).stem}-{key}.o"
        if cached is not None and cached.is_file():
            shutil.copyfile(cached, cwd / f"{source}.o")
        else:
            _checked(full, _run(full, cwd), cwd / f"{source}.o")
            if cached is not None:
                cached.parent.mkdir(parents=True, exist_ok=True)
                partial = cached.with_name(f"{cached.name}.{os.getpid()}.partial")
                shutil.copyfile(cwd / f"{source}.o", partial)
                os.replace(partial, cached)
        objects.append(f"{source}.o")
    full = list(command) + list(COMPILE_FLAGS) + list(flags) + [
        f"-ffile-prefix-map={cwd}=.", "-I.", f"-I{_fmi_include_dir()}", "-o", output, *objects,
        *[s for s in sources if s == VALUES_SOURCE_NAME or not s.endswith(".c")]]
    _checked(full, _run(full, cwd), cwd / output)
    return (cwd / output).read_bytes()


def universal_mach_o(slices):
    """A fat (universal) Mach-O file of thin 64-bit slices [(cputype, cpusubtype, bytes)], 2^14-aligned.

    What Apple's ``lipo -create`` writes (big-endian fat header, one fat_arch per slice); macOS loads the
    slice of its CPU, so one ``darwin64`` library serves Intel and Apple-silicon Macs.
    """
    align = 14
    offset = 1 << align
    header = struct.pack(">II", 0xCAFEBABE, len(slices))
    body = b""
    for cputype, subtype, data in slices:
        header += struct.pack(">iiIII", cputype, subtype, offset + len(body), len(data), align)
        body += data
        body += b"\0" * ((-len(body)) % (1 << align))
    return header + b"\0" * (offset - len(header)) + body


def thin_mach_o_cpu(data):
    """(cputype, cpusubtype) of a thin 64-bit little-endian Mach-O file."""
    magic, cputype, subtype = struct.unpack("<Iii", data[:12])
    if magic != 0xFEEDFACF:
        raise NativeFmuError("not a thin 64-bit little-endian Mach-O file")
    return cputype, subtype


def _compile(platform, sources, header, model_identifier, system_compiler, object_cache=None):
    """The library for one platform from ``sources`` ({name: bytes}, the generated values included) and the
    header; objects of unchanged sources are taken from ``object_cache`` (a folder) when given."""
    target = PLATFORMS[platform]
    with tempfile.TemporaryDirectory(prefix="armcosim_native_fmu_") as tmp:
        tmp = Path(tmp)
        for name, data in sources.items():
            (tmp / name).write_bytes(data)
        (tmp / CONFIG_HEADER_NAME).write_bytes(header)
        c_files = [name for name in sources if name.endswith(".c")]
        output = model_identifier + target.suffix
        if target.native and system_compiler is not None:
            flags = ["-fPIC", "-s"] if platform == "linux64" else []
            return _compile_one(system_compiler, flags, c_files + ["-lm"], output, tmp, object_cache)
        zig = zig_compiler()
        built = []
        for zig_target in target.zig_targets:
            flags = ["-target", zig_target]
            libraries = []
            if platform == "linux64":
                flags += ["-fPIC", "-s"]
                libraries = ["-lm"]
            elif platform == "win64":
                flags += ["-s"]
            name = f"{zig_target}_{output}"
            # the host's platform only (a build for this machine) takes its objects from the cache
            cache = object_cache if target.native else None
            built.append(_compile_one(zig, flags, c_files + libraries, name, tmp, cache))
        if len(built) == 1:
            return built[0]
        return universal_mach_o([(*thin_mach_o_cpu(data), data) for data in built])


def _package_version():
    try:
        return version("planar-arm-cosim")
    except PackageNotFoundError:
        return "unknown"


def _guid(parts):
    digest = hashlib.sha256()
    for part in parts:
        digest.update(len(part).to_bytes(8, "little"))
        digest.update(part)
    return f"{{{uuid.uuid5(uuid.NAMESPACE_URL, 'urn:planar-arm-cosim:native-fmu:' + digest.hexdigest())}}}"


def write_native_fmu(
    path,
    *,
    model_identifier,
    model_source,
    variables,
    description,
    log_categories,
    default_experiment,
    co_simulation=True,
    model_exchange=False,
    number_of_states=0,
    number_of_event_indicators=0,
    model_constants=None,
    model_sources=(),
    model_hooks=(),
    platforms=None,
    compiler=None,
    object_cache=None,
):
    """Write a native FMI 2.0 FMU: the C layer, the model ``model_source`` and its variable table.

    Parameters
    ----------
    path : path-like
        The ``.fmu`` to write (its folder must exist; an existing file is replaced).
    model_identifier : str
        A C identifier: the libraries' name and the modelName.
    model_source : str
        The model's C file in ``fmu_src/c`` (e.g. ``"planar_arm.c"``).
    variables : sequence of armcosim_model_description.Var
        The table: value references follow its order.
    description : str
    log_categories : sequence of (name, description)
    default_experiment : (start, stop, step)
        The step is also the time scale of fmi2DoStep's continuity check.
    co_simulation, model_exchange : bool
        The interfaces the model implements (``model_source`` must define the ME functions of
        model.h for ``model_exchange``).
    number_of_states, number_of_event_indicators : int
        Model Exchange.
    model_constants : mapping of str to float, optional
        Numbers the model's C file needs from Python, written as ``MODEL_<name>`` into its header.
    model_sources : sequence of str
        Further files of ``fmu_src/c`` the model is built with (its helpers: ``.c`` and ``.h``).
    model_hooks : sequence of str
        The layer's optional calls the model implements (:data:`MODEL_HOOKS`).
    platforms : sequence of str or str, optional
        Some of :data:`PLATFORMS` (default all); a comma-separated string is accepted.
    compiler : str or sequence of str, optional
        The system C compiler for this machine's platform (default: ``$CC``, ``cc``, ``gcc``, ``clang``;
        Zig's if there is none).
    object_cache : path-like, optional
        A folder for the compiled objects of the layer and the model: FMUs of the same table whose values
        differ (one per design) then compile only their values.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    NativeFmuError
        A bad identifier, platform, or variable table.
    CompilerNotFoundError
        No C compiler for a platform asked for.
    CompilationError
        A compiler failed or warned (its output included).
    """
    problems = []
    if not (isinstance(model_identifier, str) and _IDENTIFIER.match(model_identifier)):
        problems.append(f"model_identifier must be a C identifier (letters, digits, _; not starting with a digit), "
                        f"got {model_identifier!r}")
    try:
        platforms = check_platforms(platforms)
    except UnsupportedPlatformError as error:
        problems.extend(error.problems)
    if problems:
        raise NativeFmuError(problems)
    native = _this_platform()
    system_compiler = None
    if native in platforms:
        try:
            system_compiler = find_c_compiler(compiler)
        except CompilerNotFoundError:
            if compiler is not None:
                raise
            zig_compiler()  # no system compiler: Zig builds this platform too, if it is there
    sources = {name: c_source_path(name).read_bytes()
               for name in LAYER_SOURCES + (model_source,) + tuple(model_sources)}
    interfaces = {}
    source_files = [LAYER_SOURCES[0], model_source] + [name for name in model_sources if name.endswith(".c")] + [
        VALUES_SOURCE_NAME]
    if model_exchange:
        interfaces["model_exchange"] = {"modelIdentifier": model_identifier, "needsExecutionTool": "false",
                                        **description_writer.MODEL_EXCHANGE_CAPABILITIES, "SourceFiles": source_files}
    if co_simulation:
        interfaces["co_simulation"] = {"modelIdentifier": model_identifier, "needsExecutionTool": "false",
                                       **description_writer.CO_SIMULATION_CAPABILITIES, "SourceFiles": source_files}

    def texts(guid):
        header = config_header(variables, guid, model_identifier, default_experiment[2], co_simulation,
                               model_exchange, number_of_states, number_of_event_indicators,
                               model_constants, model_hooks).encode("utf-8")
        root = description_writer.model_description(
            model_name=model_identifier, guid=guid, description=description, variables=variables,
            generation_tool="planar-arm-cosim cosim.fmi.native_fmu (native C, FMI 2.0)",
            log_categories=log_categories, default_experiment=default_experiment, version=_package_version(),
            number_of_event_indicators=number_of_event_indicators, **interfaces)
        values = config_values(variables, guid, model_identifier, default_experiment[2]).encode("utf-8")
        return header, values, description_writer.to_bytes(root)

    header, values, xml = texts(_GUID_PLACEHOLDER)
    guid = _guid([sources[name] for name in sorted(sources)] + [header, values, xml])
    header, values, xml = texts(guid)
    sources[VALUES_SOURCE_NAME] = values
    entries = [("modelDescription.xml", xml), (f"sources/{CONFIG_HEADER_NAME}", header)]
    entries += [(f"sources/{name}", data) for name, data in sources.items()]
    for platform in platforms:
        library = _compile(platform, sources, header, model_identifier, system_compiler, object_cache)
        entries.append((f"binaries/{platform}/{model_identifier}{PLATFORMS[platform].suffix}", library))
    return write_zip_entries(sorted(entries), path)
