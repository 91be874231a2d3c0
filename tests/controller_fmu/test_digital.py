"""controller_fmu.digital: every public name of the digital controller, from where users import it.

The designs themselves are tested beside their modules: tests/controller_fmu/test_delta_design.py
(any plant) and test_digital_manipulator.py (the arm).
"""
import pytest

import controller_fmu
from controller_fmu import delta_design, digital, digital_manipulator


@pytest.mark.parametrize("name", digital.__all__)
def test_every_name_is_the_defining_modules_own(name):
    defining = delta_design if name in delta_design.__all__ else digital_manipulator
    assert name in defining.__all__
    assert getattr(digital, name) is getattr(defining, name)


def test_the_modules_public_names_are_all_here():
    wanted = set(delta_design.__all__) | set(digital_manipulator.__all__)
    # the validation helpers the two modules share are theirs, not the digital controller's API
    wanted -= {"checked_sample_period", "is_finite_real"}
    assert wanted == set(digital.__all__)


@pytest.mark.parametrize("name", ["DigitalDesign", "digital_design", "digital_place"])
def test_the_package_exports_the_entry_points(name):
    assert getattr(controller_fmu, name) is getattr(digital, name)
