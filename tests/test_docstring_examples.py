"""The examples in the docstrings of the math and master modules run and give what they show."""
import doctest
import importlib

import pytest

MODULES = [
    "controller_fmu.polynomial_matrix",
    "controller_fmu.companion_form",
    "controller_fmu.structure_theorem",
    "controller_fmu.eliminant_matrix",
    "controller_fmu.poles",
    "controller_fmu.design",
    "controller_fmu.manipulator",
    "controller_fmu.discretization",
    "controller_fmu.digital",
    "controller_fmu.delta_design",
    "controller_fmu.digital_manipulator",
    "controller_fmu.errors",
    "controller_fmu.input_history",
    "controller_fmu.step_map_cache",
    "controller_fmu.reduced_order",
    "plant_fmu.parameters",
    "plant_fmu.dynamics",
    "plant_fmu.linearization",
    "plant_fmu.kinematics",
    "plant_fmu.accuracy",
    "plant_fmu",
    "fmu_src.armcosim_fmu_state",
    "cosim.errors",
    "cosim.fmi.system",
    "cosim.fmi.master",
    "cosim.fmi.native_fmu",
    "cosim.analysis.coupling",
    "cosim.analysis.reference",
    "cosim.analysis.linear_loop",
    "cosim.analysis.sampled_loop",
    "cosim.analysis.model_reduction",
    "cosim.thesis.printed",
    "cosim.thesis.signals",
    "cosim.thesis.metrics",
    "cosim.thesis.sweep",
    "cosim.thesis.conclusions_tables",
    "cosim.thesis.threshold_search",
    "cosim.thesis.progress",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    failures, tried = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert tried and failures == 0
