"""Session fixtures: the FMUs extracted once (built once by tests/conftest.py)."""
import pytest

from .fmpy_harness import Extracted

# fmu_paths (the FMUs built once per session) lives in tests/conftest.py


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
