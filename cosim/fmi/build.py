"""Build the project's FMI 2.0 co-simulation FMUs with pythonfmu.

``build_fmus(out_dir)`` writes PlanarArm.fmu, PlanarArmLinear.fmu, PolePlacementController.fmu and
DigitalPolePlacementController.fmu. Each bundles, as pythonfmu project files, the packages
``plant_fmu`` and ``controller_fmu`` and the shared slave modules of ``fmu_src``
(``armcosim_fmi_support``, ``armcosim_arm_common``, ``armcosim_controller_common``). The build is
deterministic: the model description carries no date and a GUID derived from its content and the
bundled sources, and the archive is rewritten with sorted entries, fixed timestamps and no byte code.
No network access.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import tempfile
import zipfile
from pathlib import Path

from pythonfmu import FmuBuilder

from fmu_src import armcosim_arm_variables

from .archive import write_zip_entries
from .native_fmu import write_native_fmu

__all__ = ["FMU_NAMES", "NATIVE_FMU_NAMES", "build_fmus", "build_native_fmus"]

# the installed (or checked-out) top level that holds plant_fmu, controller_fmu and fmu_src
_REPO = Path(__file__).resolve().parents[2]
_FMU_SRC = _REPO / "fmu_src"

#: FMU name -> (slave script, shared modules of fmu_src it needs besides the support module).
_FMUS = {
    "PlanarArm": ("planar_arm.py", ("armcosim_arm_common.py", "armcosim_arm_variables.py")),
    "PlanarArmLinear": ("planar_arm_linear.py", ("armcosim_arm_common.py", "armcosim_arm_variables.py")),
    "PolePlacementController": ("pole_placement_controller.py", ("armcosim_controller_common.py",)),
    "DigitalPolePlacementController": ("digital_pole_placement_controller.py", ("armcosim_controller_common.py",)),
}
FMU_NAMES = tuple(_FMUS)

#: Bundled into every FMU: the slaves' lifecycle and the model-description writer.
_SUPPORT = ("armcosim_fmi_support.py", "armcosim_model_description.py")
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


#: The native C FMUs of the arm: name -> (model file in fmu_src/c, its variable table and texts).
_NATIVE_FMUS = {
    "PlanarArmC": dict(
        model_source="planar_arm.c",
        variables=armcosim_arm_variables.planar_arm_c_variables,
        description=armcosim_arm_variables.PLANAR_ARM_C_DESCRIPTION,
        log_categories=armcosim_arm_variables.PLANAR_ARM_C_LOG_CATEGORIES,
        default_experiment=armcosim_arm_variables.DEFAULT_EXPERIMENT,
        model_exchange=True,
        number_of_states=len(armcosim_arm_variables.ARM_STATES),
        number_of_event_indicators=4,
    ),
}
NATIVE_FMU_NAMES = tuple(_NATIVE_FMUS)


def build_native_fmus(out_dir, platforms=None, compiler=None):
    """Build the native C FMUs (PlanarArmC: Co-Simulation and Model Exchange) with the C layer.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Output folder (created if missing); existing FMUs of the same names are overwritten.
    platforms : sequence of str or str, optional
        Binaries to build, some of :data:`cosim.fmi.native_fmu.PLATFORMS` (default all).
    compiler : str, optional
        The system C compiler for this machine's platform (default ``$CC``, ``cc``, ...; Zig's without one).

    Returns
    -------
    dict of str -> pathlib.Path
        FMU name -> path of the written ``.fmu``.

    Raises
    ------
    cosim.fmi.native_fmu.NativeFmuError, CompilerNotFoundError, CompilationError
        From the build.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    built = {}
    for name, spec in _NATIVE_FMUS.items():
        options = dict(spec)
        options["variables"] = options["variables"]()
        built[name] = write_native_fmu(out_dir / f"{name}.fmu", model_identifier=name, platforms=platforms,
                                       compiler=compiler, **options)
        logger.info("built %s", built[name])
    return built
