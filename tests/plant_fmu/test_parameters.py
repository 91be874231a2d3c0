"""ArmParameters: Table II.1 values, Eq. II.2.2 constants, validation."""

import dataclasses
import doctest
import importlib
import math

import numpy as np
import pytest

from plant_fmu.errors import InvalidParameterError
from plant_fmu.parameters import TABLE_II_1, ArmParameters


def test_defaults_are_table_ii_1():
    p = ArmParameters()
    assert (p.m1, p.m2, p.I1, p.I2) == (3.343, 4.813, 0.073, 0.156)
    assert (p.lc1, p.lc2, p.l1, p.l2) == (0.084, 0.16, 0.42, 0.42)
    assert (p.kf, p.kv, p.ktau, p.tau_max) == (0.2, 34.2, 949.2, 4.3)
    assert TABLE_II_1 == p
    assert p.as_tuple() == (3.343, 4.813, 0.073, 0.156, 0.084, 0.16, 0.42, 0.42, 0.2, 34.2, 949.2, 4.3, 0.0)


def test_k_constants_by_hand():
    # Eq. II.2.2, worked by hand from Table II.1:
    # k1 = 4.813 * 0.42 * 0.16 = 0.3234336
    # k2 = 0.073 + 0.156 + 3.343 * 0.084^2 + 4.813 * (0.42^2 + 0.16^2)
    #    = 0.229 + 3.343 * 0.007056 + 4.813 * 0.2020 = 0.229 + 0.023588208 + 0.972226 = 1.224814208
    # k3 = 0.156 + 4.813 * 0.0256 = 0.156 + 0.1232128 = 0.2792128
    p = TABLE_II_1
    assert p.k1 == pytest.approx(0.3234336, rel=1e-14)
    assert p.k2 == pytest.approx(1.224814208, rel=1e-14)
    assert p.k3 == pytest.approx(0.2792128, rel=1e-14)


@pytest.mark.parametrize("theta2_deg", [0.0, 30.0, 32.61, 90.0, 135.0, -45.0, 180.0])
def test_determinant_is_the_positive_sum_of_eq_ii_2_6(theta2_deg):
    p = TABLE_II_1
    c, s = math.cos(math.radians(theta2_deg)), math.sin(math.radians(theta2_deg))
    a1 = p.k2 + 2 * p.k1 * c  # Eq. II.2.4
    a2 = p.k3 + p.k1 * c
    expanded = (  # Eq. II.2.6, term by term
        p.I1 * p.I2
        + p.m1 * p.I2 * p.lc1**2
        + p.m2 * p.I1 * p.lc2**2
        + p.m1 * p.m2 * p.lc1**2 * p.lc2**2
        + p.m2 * p.I2 * p.l1**2
        + p.m2**2 * p.l1**2 * p.lc2**2 * s**2
    )
    assert a1 * p.k3 - a2**2 == pytest.approx(expanded, rel=1e-12)
    assert expanded > 0


def test_ints_are_coerced_to_float():
    p = ArmParameters(m1=3, kf=0)
    assert isinstance(p.m1, float) and p.m1 == 3.0
    assert isinstance(p.kf, float)
    assert ArmParameters(m2=np.float32(4.5)).m2 == 4.5


def test_friction_may_be_zero():
    assert ArmParameters(kf=0.0).kf == 0.0


@pytest.mark.parametrize(
    "changes, name",
    [
        ({"m1": -3.343}, "m1"),
        ({"m2": 0.0}, "m2"),
        ({"l2": 0.0}, "l2"),
        ({"lc1": -0.1}, "lc1"),
        ({"I2": float("nan")}, "I2"),
        ({"ktau": float("inf")}, "ktau"),
        ({"kf": -0.2}, "kf"),
        ({"tau_max": 0.0}, "tau_max"),
        ({"kv": "34.2"}, "kv"),
        ({"l1": None}, "l1"),
    ],
)
def test_bad_constant_is_named_with_its_value(changes, name):
    with pytest.raises(InvalidParameterError) as info:
        ArmParameters(**changes)
    message = str(info.value)
    assert message.startswith(name + " ")
    assert repr(changes[name]) in message
    assert len(info.value.problems) == 1
    assert isinstance(info.value, ValueError)


def test_all_problems_reported_at_once():
    with pytest.raises(InvalidParameterError) as info:
        ArmParameters(m1=-1.0, l2=0.0, I1=float("nan"), kf=-1.0)
    problems = info.value.problems
    assert len(problems) == 4
    for name, value in (("m1", "-1.0"), ("l2", "0.0"), ("I1", "nan"), ("kf", "-1.0")):
        assert any(p.startswith(name + " ") and value in p for p in problems), (name, problems)
    assert "[kg]" in str(info.value) and "[m]" in str(info.value)


def test_replace_returns_validated_copy():
    p = TABLE_II_1.replace(kf=0.0, m2=5.0)
    assert (p.kf, p.m2) == (0.0, 5.0)
    assert TABLE_II_1.kf == 0.2 and TABLE_II_1.m2 == 4.813
    with pytest.raises(InvalidParameterError, match="m2"):
        TABLE_II_1.replace(m2=-5.0)


def test_replace_unknown_names_all_listed():
    with pytest.raises(InvalidParameterError) as info:
        TABLE_II_1.replace(mass=1.0, k1=2.0)
    assert len(info.value.problems) == 2
    assert "'k1'" in str(info.value) and "'mass'" in str(info.value)


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        TABLE_II_1.m1 = 1.0


@pytest.mark.parametrize(
    "module",
    ["plant_fmu", "plant_fmu.parameters", "plant_fmu.dynamics", "plant_fmu.linearization",
     "plant_fmu.kinematics"],
)
def test_docstring_examples_run(module):
    result = doctest.testmod(importlib.import_module(module), verbose=False)
    assert result.failed == 0
