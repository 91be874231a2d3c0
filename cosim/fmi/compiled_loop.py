"""The master's hot loop compiled for this machine (``c/jacobi_steps.c``), where a C compiler is.

:class:`cosim.fmi.adapter.JacobiCalls` steps a block of Jacobi communication steps either in Python
(ctypes: some 1 us per FMI call) or, through :func:`jacobi_steps_function`, in C (the recorded
samples' reads too): the same FMI calls, with the same arguments and in the same order, so the
results are the same to the last bit (``tests/cosim/fmi/test_compiled_loop.py``). The library is
built once per machine with the system C compiler or Zig's (:mod:`cosim.fmi.native_fmu`), into
:func:`cache_folder`, and found there again by the SHA-256 of its source and compiler command. Where it cannot be built (no compiler, a cache
folder that cannot be written), the Python loop runs: slower, the same numbers.
"""
import ctypes
import functools
import hashlib
import importlib.resources
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from .native_fmu import CompilerNotFoundError, find_c_compiler, zig_compiler

__all__ = ["cache_folder", "jacobi_steps_function", "DoStepCall", "GetRealCall", "SetRealCall", "Copy", "InputCall"]

SOURCE_NAME = "jacobi_steps.c"
FLAGS = ("-std=c99", "-O2", "-shared", "-Wall", "-Wextra")
_SUFFIX = {"win32": ".dll", "darwin": ".dylib"}


class DoStepCall(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("component", ctypes.c_void_p)]


class GetRealCall(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("component", ctypes.c_void_p), ("references", ctypes.c_void_p),
                ("count", ctypes.c_size_t), ("values", ctypes.c_void_p)]


SetRealCall = GetRealCall  # the same layout (the values are const for a set)


class Copy(ctypes.Structure):
    _fields_ = [("target", ctypes.c_void_p), ("source", ctypes.c_void_p)]


class InputCall(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("component", ctypes.c_void_p), ("references", ctypes.c_void_p),
                ("count", ctypes.c_size_t), ("values", ctypes.c_void_p), ("table", ctypes.c_void_p),
                ("changes", ctypes.c_void_p)]


def cache_folder():
    """Where the compiled loop is kept: ``$ARMCOSIM_CACHE_DIR``, else the user's cache folder
    (``%LOCALAPPDATA%``, ``~/Library/Caches``, ``$XDG_CACHE_HOME`` or ``~/.cache``) + ``armcosim``."""
    configured = os.environ.get("ARMCOSIM_CACHE_DIR", "").strip()
    if configured:
        return Path(configured)
    if sys.platform == "win32" and os.environ.get("LOCALAPPDATA"):
        return Path(os.environ["LOCALAPPDATA"]) / "armcosim"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "armcosim"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "armcosim"


def _compiler():
    try:
        return find_c_compiler()
    except CompilerNotFoundError:
        return zig_compiler()  # raises CompilerNotFoundError too when there is no Zig either


def _built_library():
    source = Path(str(importlib.resources.files("cosim.fmi") / "c" / SOURCE_NAME))
    command = _compiler() + list(FLAGS) + ([] if sys.platform == "win32" else ["-fPIC"])
    key = hashlib.sha256(source.read_bytes() + repr(command).encode() + sys.platform.encode()).hexdigest()[:16]
    path = cache_folder() / f"jacobi_steps-{key}{_SUFFIX.get(sys.platform, '.so')}"
    if path.is_file():
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="armcosim_loop_") as folder:
        output = Path(folder) / path.name
        result = subprocess.run(command + ["-o", str(output), str(source)], capture_output=True, text=True,
                                check=False, timeout=600)
        if result.returncode != 0 or not output.is_file():
            raise OSError(f"compiling {source.name} failed: {(result.stdout + result.stderr).strip()[:300]}")
        partial = path.with_name(f"{path.name}.{os.getpid()}.partial")
        partial.write_bytes(output.read_bytes())
        os.replace(partial, path)  # whole or not at all, also when several processes build it at once
    return path


@functools.lru_cache(maxsize=None)
def jacobi_steps_function():
    """The compiled ``jacobi_steps`` (a ctypes function), or None where it cannot be built here.

    Returns
    -------
    ctypes function or None
        ``jacobi_steps(first, count, times, steps, inputs, n_in, do_steps, n_do, gets, n_get, copies, n_copy,
        sets, n_set, record, reads, n_read, rows, capacity, recorded, completed, status) -> long``: -1 when
        the block is done, else the number of the failed call or of a recorded value that is not finite (see
        ``c/jacobi_steps.c``); every argument a ctypes object of its C type (no argtypes).
    """
    try:
        library = ctypes.CDLL(str(_built_library()))
    except (CompilerNotFoundError, OSError, subprocess.SubprocessError):
        return None
    function = library.jacobi_steps
    function.restype = ctypes.c_long
    # no argtypes: the caller passes ctypes objects of the C types (c_size_t, c_void_p, arrays of the
    # structures, byref of c_size_t and c_int), built once; converting them on every call costs more
    return function
