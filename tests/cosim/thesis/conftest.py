"""Fixtures of the thesis-layer tests."""
from pathlib import Path

import pytest
from pythonfmu import FmuBuilder


@pytest.fixture(scope="session")
def third_party_plant(tmp_path_factory):
    """A plant FMU that holds its inputs and knows nothing of our extrapolation."""
    script = Path(__file__).parent / "third_party" / "third_party_arm.py"
    destination = tmp_path_factory.mktemp("third_party")
    return Path(FmuBuilder.build_FMU(script, dest=destination))
