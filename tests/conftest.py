"""Fixtures shared by the test packages."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.fmi.build import build_fmus, build_native_fmus
from cosim.thesis.experiments import build_closed_loop_c
from cosim.thesis.native import export_c_controller


@pytest.fixture(scope="session")
def fmu_paths(tmp_path_factory):
    """The FMUs of cosim.fmi.build (FMU_NAMES), built once per session into a temporary folder."""
    return build_fmus(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def native_fmu_paths(tmp_path_factory):
    """The native C FMUs of ``armcosim build`` (binaries for every platform), built once per session:
    PlanarArmC, DigitalPolePlacementControllerC (the default design) and ClosedLoopC."""
    out = tmp_path_factory.mktemp("native_fmus")
    paths = build_native_fmus(out)
    paths["DigitalPolePlacementControllerC"] = export_c_controller(out, (0.0, 0.0), 1e-3)
    paths["ClosedLoopC"] = build_closed_loop_c(out, paths["PlanarArmC"], paths["DigitalPolePlacementControllerC"])
    return paths


#: The preloaded guard that makes a write into an unloaded FMU library's freed state crash at once
#: (pythonfmu 0.7.0's exit-time defect) instead of corrupting the heap by luck.
GUARD_SOURCE = Path(__file__).parent / "fmu_src" / "c" / "guard_deleted.c"


@pytest.fixture(scope="session")
def guard_library(tmp_path_factory):
    """GUARD_SOURCE compiled for LD_PRELOAD (Linux, with a C compiler; else the test is skipped)."""
    if not sys.platform.startswith("linux"):
        pytest.skip("the defect and the preloaded guard are Linux's")
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler")
    library = tmp_path_factory.mktemp("guard") / "guard_deleted.so"
    subprocess.run([compiler, "-shared", "-fPIC", "-O1", "-Wall", "-Werror", "-o", str(library), str(GUARD_SOURCE)],
                   check=True, capture_output=True, text=True)
    return library
