"""The host's side of pythonfmu 0.7.0's exit-time write into its freed Python state.

On Linux the export library of a pythonfmu FMU keeps its Python state in a static ``pyState`` (a
``std::shared_ptr``) that the process's exit handlers destroy; the library's destructor
(``finalizePythonInterpreter``, run later by the dynamic loader's ``_dl_fini``) then resets it again
and decrements the use count inside the freed control block. Depending on the heap's state at exit that
write is harmless or corrupts malloc's lists, and the process aborts after its work is done ("corrupted
double-linked list", exit status 134 / -6) -- in a pytest run, in another library's clean-up at exit.
Unloading does not avoid it: the export library defines ``STB_GNU_UNIQUE`` symbols (libstdc++'s), which
make the dynamic loader keep it loaded until the process ends, whatever ``dlclose`` is called.

The FMUs that :mod:`cosim.fmi.build` writes mend this themselves
(``armcosim_pythonfmu_workarounds.release_at_exit``, defect 3); any other pythonfmu FMU -- one built
with pythonfmu's own ``FmuBuilder``, like the tests' tiny loop, or someone else's -- does not, and a
process that ran one through :class:`cosim.fmi.master.Master` aborted now and then at exit.
:func:`release_at_exit` (installed by :mod:`cosim.fmi.extraction`, which loads every library the master
runs) has the interpreter call ``finalizePythonInterpreter`` of every FMU library still loaded at its
own exit (Python's ``atexit``, which runs before the C exit handlers), so that the pointer is null when
the late calls come and they do nothing. The call is the one the library's destructor makes; a second
call, or one on a library whose state was released already, does nothing. (On Windows the library's
``DllMain`` resets the state before the C++ runtime's clean-up; the defect is Linux's.)
"""
import atexit
import ctypes
import os
import sys
import threading

__all__ = ["loaded_fmu_libraries", "release_pythonfmu_states", "release_at_exit"]

#: The folder of an FMU's Linux library inside its extraction (FMI 2.0, section 2.3).
_FMU_BINARIES = "/binaries/linux64/"

_INSTALLED = False
_LOCK = threading.Lock()


class _PhdrInfo(ctypes.Structure):
    """The first two members of glibc's ``struct dl_phdr_info`` (the rest are not read)."""

    _fields_ = [("address", ctypes.c_void_p), ("name", ctypes.c_char_p)]


_PHDR_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(_PhdrInfo), ctypes.c_size_t, ctypes.c_void_p)


def loaded_fmu_libraries():
    """The paths (as loaded) of the FMU libraries (``.../binaries/linux64/*.so``) this process has loaded,
    also those whose folder was removed since. Empty except on Linux."""
    if not sys.platform.startswith("linux"):
        return []
    names = []

    def collect(info, size, data):
        name = info.contents.name
        if name:
            names.append(os.fsdecode(name))
        return 0

    ctypes.CDLL(None).dl_iterate_phdr(_PHDR_CALLBACK(collect), None)
    return [name for name in names if _FMU_BINARIES in name and name.endswith(".so")]


def release_pythonfmu_states():
    """Call ``finalizePythonInterpreter`` of every loaded pythonfmu export library (one that exports it);
    the others are left alone. Returns the paths of the libraries called."""
    called = []
    for path in loaded_fmu_libraries():
        try:
            # only a library still loaded (matched by the name it was loaded under, even if the file is
            # gone): RTLD_NOLOAD neither loads nor initialises one
            library = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
        except OSError:
            continue
        finalize = getattr(library, "finalizePythonInterpreter", None)
        if finalize is None:
            continue
        finalize.restype = None
        finalize.argtypes = []
        finalize()  # a CDLL call releases the GIL, as a PyState's thread may need it
        called.append(path)
    return called


def release_at_exit():
    """Have :func:`release_pythonfmu_states` run when the interpreter exits (once per process, however
    often called). Call it before registering exit handlers that may still free FMU instances: Python
    runs its exit handlers last registered first."""
    global _INSTALLED
    with _LOCK:
        if not _INSTALLED:
            atexit.register(release_pythonfmu_states)
            _INSTALLED = True
