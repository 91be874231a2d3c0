"""Each version of an FMU file extracted once per process, its shared library loaded once, for all its
instances.

A study instantiates the same few FMUs hundreds of times: unzipping the archive and loading its
library for every instance cost more than a short run. FMI 2.0 lets an importer create several
instances from one extracted FMU and one loaded library (the instance is the fmi2Component that
fmi2Instantiate returns; all state belongs to it) unless the model description says
``canBeInstantiatedOnlyOncePerProcess="true"``; such an FMU keeps a folder of its own per instance here.

:func:`acquire` gives an instance the :class:`Extraction` of its FMU file -- shared by every instance of
that version of the file (:func:`cosim.fmi.identity.file_version`: a rebuilt FMU at the same path is
extracted afresh) -- and :func:`release` hands it back. A shared extraction keeps its folder, and one
reference of its own to the loaded library (:attr:`Extraction.library`, a never instantiated
:class:`fmpy.fmi2.FMU2Slave`), for as long as the process runs: every instance loads the library again
(dlopen and LoadLibrary count references, so freeing one instance unloads nothing under another) and
frees its own reference. (A pythonfmu export library stays loaded until the process ends whatever
is freed: :mod:`cosim.fmi.pythonfmu_exit` releases its Python state at exit.) Folders of idle
extractions of files that changed or vanished, and the oldest idle ones beyond :data:`IDLE_LIMIT`, are
removed; all at process exit. An extraction one of whose
instances returned fmi2Fatal is retired: its instances end as they are, new ones get a new extraction
and a newly loaded copy of the library (FMI 2.0: after fmi2Fatal the model's computations are corrupted).
"""
import atexit
import os
import shutil
import tempfile
import threading
from pathlib import Path

from fmpy import extract
from fmpy.fmi2 import FMU2Slave

from . import pythonfmu_exit
from .identity import file_version

__all__ = ["Extraction", "acquire", "release", "shared_extractions", "IDLE_LIMIT"]

#: Extractions kept while no instance uses them (the most recently used).
IDLE_LIMIT = 32


class Extraction:
    """An FMU archive extracted into a folder, where its instances load their library from.

    Attributes
    ----------
    folder : pathlib.Path
    shared : bool
        Shared by the instances of this version of the file (:func:`acquire`); else one instance's own.
    library : fmpy.fmi2.FMU2Slave or None
        A shared extraction's own reference to the loaded library (never instantiated); None otherwise.
    users : int
        Instances using a shared extraction now.
    retired : bool
        One of its instances returned fmi2Fatal: no new instance uses it.
    """

    def __init__(self, fmu, description, folder, remove, key=None):
        self.folder = Path(folder)
        self.shared = key is not None
        self.library = None
        self.users = 0
        self.retired = False
        self.key = key  # the file version of a shared extraction
        self._remove = remove
        try:
            extract(str(fmu), unzipdir=str(self.folder))
            if self.shared:
                self.library = FMU2Slave(guid=description.guid, unzipDirectory=str(self.folder),
                                         modelIdentifier=description.coSimulation.modelIdentifier)
        except BaseException:
            self.remove()
            raise

    def remove(self):
        """Release the extraction's own reference to the library (every instance holds one of its own,
        so this unloads nothing an instance runs) and remove the folder if it is a temporary one."""
        if self.library is not None:
            library, self.library = self.library, None
            library.freeLibrary()
        if self._remove:
            shutil.rmtree(self.folder, ignore_errors=True)


class _Registry:
    """The shared extractions of this process, by file version; thread-safe."""

    def __init__(self):
        self._lock = threading.Lock()
        self._extractions = {}  # file version -> Extraction, the least recently used first
        self._process = os.getpid()

    def _own(self):
        """Forget (never remove) what a parent process had extracted before it forked this one."""
        if self._process != os.getpid():
            self._extractions, self._process = {}, os.getpid()

    def acquire(self, fmu, description):
        key = file_version(fmu)
        with self._lock:
            self._own()
            extraction = self._extractions.pop(key, None)
            if extraction is None:
                extraction = Extraction(fmu, description, tempfile.mkdtemp(prefix="armcosim-"), remove=True, key=key)
            self._extractions[key] = extraction
            extraction.users += 1
            self._remove_idle(lambda other: other.key[0] == key[0] and other.key != key)  # older versions
            return extraction

    def release(self, extraction, retire=False):
        with self._lock:
            self._own()
            extraction.users -= 1
            if retire and self._extractions.get(extraction.key) is extraction:
                del self._extractions[extraction.key]
            extraction.retired = extraction.retired or retire
            if extraction.users > 0:
                return
            if extraction.retired:
                extraction.remove()
            else:
                self._remove_idle(_changed)

    def _remove_idle(self, stale):
        """Remove the idle extractions for which ``stale(extraction)``, then the least recently used
        idle ones beyond IDLE_LIMIT."""
        idle = [extraction for extraction in self._extractions.values() if extraction.users == 0]
        removed = [extraction for extraction in idle if stale(extraction)]
        kept = [extraction for extraction in idle if extraction not in removed]
        for extraction in removed + kept[:max(0, len(kept) - IDLE_LIMIT)]:
            del self._extractions[extraction.key]
            extraction.remove()

    def remove_all(self):
        """At process exit: every shared extraction."""
        with self._lock:
            self._own()
            extractions, self._extractions = list(self._extractions.values()), {}
        for extraction in extractions:
            extraction.remove()

    def snapshot(self):
        """``{file version: users}`` of the shared extractions now."""
        with self._lock:
            self._own()
            return {key: extraction.users for key, extraction in self._extractions.items()}


def _changed(extraction):
    """Whether the file of an extraction is no longer the version it was extracted from."""
    try:
        return file_version(extraction.key[0]) != extraction.key
    except OSError:  # gone
        return True


_REGISTRY = _Registry()
# pythonfmu libraries stay loaded until the process ends (cosim.fmi.pythonfmu_exit): their Python state
# released when the interpreter exits, after every other handler registered later (this one included)
pythonfmu_exit.release_at_exit()
atexit.register(_REGISTRY.remove_all)


def acquire(fmu, description, directory=None):
    """The extraction an instance of ``fmu`` loads from; hand it back with :func:`release`.

    Parameters
    ----------
    fmu : path-like
        The ``.fmu`` archive.
    description : fmpy.model_description.ModelDescription
        Its model description (the GUID, model identifier and capability flags are read).
    directory : path-like, optional
        Extract into this folder for this instance alone, and leave it there. Default: the shared
        extraction of this version of the file, or a temporary folder of the instance's own (removed
        by :func:`release`) if the FMU can be instantiated only once per process.

    Returns
    -------
    Extraction

    Examples
    --------
    >>> extraction = acquire("PlanarArmC.fmu", model_description("PlanarArmC.fmu"))   # doctest: +SKIP
    >>> extraction.folder, extraction.shared                       # doctest: +SKIP
    (PosixPath('/tmp/armcosim-...'), True)
    >>> release(extraction)                                        # doctest: +SKIP
    """
    if directory is not None:
        return Extraction(fmu, description, directory, remove=False)
    if description.coSimulation.canBeInstantiatedOnlyOncePerProcess:
        return Extraction(fmu, description, tempfile.mkdtemp(prefix="armcosim-"), remove=True)
    return _REGISTRY.acquire(fmu, description)


def release(extraction, retire=False):
    """Hand back an extraction from :func:`acquire` when its instance is freed (its library reference
    released). ``retire``: the instance returned fmi2Fatal; no new instance will use this extraction.
    An extraction of the instance's own is removed now (if it was a temporary folder)."""
    if extraction.shared:
        _REGISTRY.release(extraction, retire)
    else:
        extraction.remove()


def shared_extractions():
    """``{(path, size, mtime_ns): number of instances using it}`` for the shared extractions of this
    process."""
    return _REGISTRY.snapshot()
