"""Workarounds for two defects of pythonfmu 0.7.0 (the version pyproject.toml pins).

Bundled as the top-level module ``armcosim_pythonfmu_workarounds`` into every pythonfmu FMU that
``cosim.fmi.build`` writes; ``armcosim_fmi_support.CosimSlave`` applies both. Read from pythonfmu's
C++ sources; tests/fmu_src/test_errors.py and test_state.py fail if a release changes the behaviour.

1. Every Python exception escaping a slave method becomes ``fmi2Fatal``, and pythonfmu's handler
   then releases the slave's Python objects (instance, class, log queue) once more than it owns
   them -- and again in ``fmi2FreeInstance``/``fmi2Reset``. :func:`pin` keeps one extra reference to
   each of them per exception raised, so that a failed instance can still be freed or reset without
   a use-after-free.
2. On every fmi2Instantiate pythonfmu compiles and runs the slave script's text again (its
   ``findClass``: the module's globals, a fresh locals dict), keeps a reference to every class that
   run defines (a list of its ``__mro__`` it never releases), takes the class from the imported
   module anyway, and releases the module's globals once more than it owns them. Each
   instantiation would leave a new, unused copy of the class behind (its methods, their byte code,
   the class body's tables). :class:`SlaveClass`, the slaves' metaclass, returns the class the
   module already has when the class statement runs again in such a rerun, and gives the module's
   globals back the reference pythonfmu takes.
3. On Linux the export library's static ``pyState`` (a ``std::shared_ptr``) is destroyed among the
   process's exit handlers, and the library's destructor (``finalizePythonInterpreter``, run later
   by the dynamic loader) resets it again: it decrements the use count inside the freed control
   block. Depending on the heap's state at exit that write is harmless or corrupts malloc's lists,
   and the host aborts after its work is done ("corrupted double-linked list", exit status -6), as
   ``fmpy simulate`` of a pythonfmu FMU does now and then. :func:`release_at_exit` has the
   interpreter call ``finalizePythonInterpreter`` once more in its own exit (Python's ``atexit``,
   which runs before those handlers), so the pointer is null when the late calls come and they do
   nothing. (On Windows the library's ``DllMain`` resets it before the C++ runtime's cleanup.)
"""
from __future__ import annotations

import atexit
import ctypes
import os
import sys
from abc import ABCMeta
from pathlib import Path
from typing import List, Set

__all__ = ["PINNED", "SlaveClass", "pin", "release_at_exit"]

#: One extra reference to (class, instance, log queue) per exception raised out of a slave. Never
#: emptied: pythonfmu may release these objects at any later call.
PINNED: List[tuple] = []

#: The export libraries whose Python state :func:`release_at_exit` releases when the interpreter
#: exits (defect 3).
RELEASED_AT_EXIT: Set[str] = set()

# Set in the locals of a rerun of a slave script once its globals got their reference back.
_RERUN_MARK = "__armcosim_rerun__"


def pin(slave):
    """Keep the slave's class, the slave and its log queue alive after an exception (defect 1).

    Call it once per exception that leaves a method pythonfmu called.
    """
    pinned = (type(slave), slave, slave.log_queue)
    PINNED.append(pinned)
    # and one reference that nothing ever releases, not even the interpreter's finalisation (which
    # clears PINNED): a master that, as FMI 2.0 requires, makes no further call on an instance that
    # returned fmi2Fatal never frees it, and its over-released objects must outlive the process
    for obj in pinned:
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))


class SlaveClass(ABCMeta):
    """The metaclass of the slaves: a slave class is created once per process (defect 2).

    An import or ``importlib.reload`` (globals and locals the same dict) creates the class as usual;
    a rerun of the script by pythonfmu's fmi2Instantiate (other locals) gets the class the module
    already has, and nothing new is created or kept.
    """

    def __new__(mcls, name, bases, namespace, **kwargs):
        frame = sys._getframe(1)  # the module-level code running the class statement
        if frame.f_code.co_name == "<module>" and frame.f_locals is not frame.f_globals:
            module = sys.modules.get(frame.f_globals.get("__name__"))
            existing = getattr(module, name, None)
            if isinstance(existing, mcls) and vars(module) is frame.f_globals:
                cell = namespace.get("__classcell__")  # zero-argument super() in the discarded body
                if cell is not None:
                    cell.cell_contents = existing
                if not frame.f_locals.get(_RERUN_MARK):  # once per rerun of the script
                    frame.f_locals[_RERUN_MARK] = True
                    ctypes.pythonapi.Py_IncRef(ctypes.py_object(frame.f_globals))
                return existing
        return super().__new__(mcls, name, bases, namespace, **kwargs)


def release_at_exit(resources):
    """Release the export library's Python state when the interpreter exits (defect 3).

    Parameters
    ----------
    resources : str
        The FMU's resources folder as pythonfmu passes it to the slave; the export library is the
        FMU's ``binaries/linux64/*.so`` beside it.
    """
    if not sys.platform.startswith("linux") or not resources:
        return
    if not RELEASED_AT_EXIT:
        atexit.register(_release_python_states)
    for library in (Path(resources).parent / "binaries" / "linux64").glob("*.so"):
        RELEASED_AT_EXIT.add(str(library))


def _release_python_states():
    for path in sorted(RELEASED_AT_EXIT):
        try:
            # only a library still loaded: RTLD_NOLOAD neither loads nor initialises one
            library = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
        except OSError:
            continue
        finalize = getattr(library, "finalizePythonInterpreter", None)
        if finalize is not None:
            finalize.restype = None
            finalize()  # a CDLL call releases the GIL, as a PyState's thread may need it
