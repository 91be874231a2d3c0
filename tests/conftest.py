"""Fixtures shared by the test packages."""
import pytest

from cosim.fmi.build import build_fmus


@pytest.fixture(scope="session")
def fmu_paths(tmp_path_factory):
    """The FMUs of cosim.fmi.build (FMU_NAMES), built once per session into a temporary folder."""
    return build_fmus(tmp_path_factory.mktemp("fmus"))
