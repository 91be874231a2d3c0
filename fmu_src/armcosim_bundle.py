"""What a pythonfmu FMU of ours bundles, and whether the modules running are those copies.

Bundled as the top-level module ``armcosim_bundle`` into every pythonfmu FMU that ``cosim.fmi.build``
writes. An FMU's ``resources`` folder holds its slave script and, as top-level modules and packages,
everything the script imports of ours (``plant_fmu``, ``controller_fmu``, the ``armcosim_*``
modules). This module reads that folder:

* :func:`bundled_source_files`, the sources the GUID is derived from at build time (so that two
  builds of different code never share a GUID, and an FMU state names the build it came from);
* :func:`fmu_guid`, the GUID the unpacked FMU was built with (its ``modelDescription.xml``);
* :func:`bundle_warnings`: all pythonfmu FMUs of a process share one interpreter and import their
  modules by name, so the first copy of a module imported is the one every FMU uses. If it is not
  this FMU's copy and differs from it, the FMU runs other code than it was built with, and says so.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Dict, List, Optional
from xml.etree import ElementTree

__all__ = ["bundle_warnings", "bundled_module_names", "bundled_source_files", "fmu_guid"]

# resources directory -> GUID of its FMU (read once from modelDescription.xml).
_GUIDS: Dict[str, Optional[str]] = {}
# resources directory -> the warnings of bundle_warnings (the modules are compared once).
_WARNINGS: Dict[str, List[str]] = {}


def bundled_source_files(resources):
    """(relative path, path) of every ``.py`` under ``resources``, sorted; none without resources."""
    if not resources:
        return []
    base = Path(resources)
    return sorted((p.relative_to(base).as_posix(), p) for p in base.rglob("*.py") if "__pycache__" not in p.parts)


def fmu_guid(resources):
    """The GUID in the ``modelDescription.xml`` beside ``resources``, or None if there is none."""
    if not resources:
        return None
    key = str(resources)
    if key not in _GUIDS:
        try:
            root = ElementTree.parse(Path(resources).parent / "modelDescription.xml").getroot()
            _GUIDS[key] = root.get("guid")
        except (OSError, ElementTree.ParseError):
            _GUIDS[key] = None
    return _GUIDS[key]


def bundled_module_names(resources):
    """The top-level modules and packages in ``resources``: its ``.py`` files and its folders with an
    ``__init__.py``, by name."""
    base = Path(resources)
    names = {p.stem for p in base.glob("*.py")}
    names.update(p.parent.name for p in base.glob("*/__init__.py"))
    return sorted(names)


def _module_files(module):
    """(relative path, file) of the module's sources: one file, or every .py of a package."""
    path = Path(module.__file__)
    if path.name == "__init__.py":
        root = path.parent
        return [
            (Path(root.name) / p.relative_to(root), p)
            for p in sorted(root.rglob("*.py"))
            if "__pycache__" not in p.parts
        ]
    return [(Path(path.name), path)]


def _compare_with_bundle(name, resources):
    """The warning for module ``name`` if it was imported from elsewhere and differs from its copy
    in ``resources``; None if it is not imported, is the bundled copy, or equals it."""
    module = sys.modules.get(name)
    if module is None or getattr(module, "__file__", None) is None:
        return None
    try:
        files = _module_files(module)
        if not files or resources in Path(module.__file__).resolve().parents:
            return None
        if not (resources / files[0][0]).exists():
            return None  # not bundled in this FMU
        for rel, loaded in files:
            copy = resources / rel
            if not copy.exists() or copy.read_bytes() != loaded.read_bytes():
                return (
                    f"module {name} was imported from {module.__file__}, whose {rel.as_posix()} differs "
                    f"from the copy bundled in this FMU ({resources}); all pythonfmu FMUs of a process "
                    f"share one interpreter, so the first copy imported is used"
                )
    except OSError:
        return None
    return None


def bundle_warnings(resources):
    """A warning for each module bundled in ``resources`` that runs from a different copy.

    The modules are compared once per process and FMU (the answer is kept).

    Parameters
    ----------
    resources : str or pathlib.Path or None
        The unpacked FMU's resources folder (pythonfmu's ``Fmi2Slave.resources``).

    Returns
    -------
    list of str
    """
    if not resources:
        return []
    key = str(resources)
    if key not in _WARNINGS:
        resources = Path(resources)
        found = (_compare_with_bundle(name, resources) for name in bundled_module_names(resources))
        _WARNINGS[key] = [warning for warning in found if warning]
    return list(_WARNINGS[key])
