"""Session fixtures: the three FMUs, built once into a temporary folder and extracted once."""
import pytest

from cosim.build import build_fmus

from .fmpy_harness import Extracted


@pytest.fixture(scope="session")
def fmu_paths(tmp_path_factory):
    return build_fmus(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def extracted(fmu_paths):
    return {name: Extracted(path) for name, path in fmu_paths.items()}


@pytest.fixture
def new_instance(extracted):
    """Factory of fresh instances, freed at the end of the test."""
    created = []

    def make(name, instance_name=None):
        instance = extracted[name].instance(instance_name)
        created.append(instance)
        return instance

    yield make
    for instance in created:
        instance.free()
