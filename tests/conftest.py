"""Fixtures shared by the test packages."""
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
