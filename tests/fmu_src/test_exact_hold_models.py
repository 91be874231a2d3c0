"""The native models that integrate a linear system exactly (fmu_src/c/exact_hold.c):
PolePlacementControllerC (pole_placement_controller.c, the design frozen) and PlanarArmLinearC
(planar_arm_linear.c) against their pythonfmu twins, PolePlacementController and PlanarArmLinear.

How close they must be. Both sides advance x(h) = Phi x + sum_k Gamma_k c_k with maps from a matrix
exponential: scipy's expm in Python, Higham's scaling and squaring with the [13/13] Pade approximant in
C, each accurate to a few units of roundoff of the map (test_the_step_maps_are_exact checks both
against 40-digit arithmetic). Everything else is the same operations in the same order. A step's
result therefore differs by at most ~(24 terms) x 2^-53 relative between the two, and over N steps of
a system that grows by at most G the differences stay below N x 24 x 2^-53 x G: for the compensator
driven open-loop for 0.2 s (N ~ 420 steps, its unstable pole +9.3 1/s: G = e^(9.3 x 0.2) ~ 6.4) that is
1.4e-11 of the largest output, and for the arm driven for 1 s (integrators: G ~ 1) 6e-12. The bound
used, 1e-10 relative, keeps a factor 7 to 16 for the rounding of the two matrix exponentials.
"""
import math

import mpmath
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from controller_fmu import manipulator_design
from controller_fmu.discretization import polynomial_hold_discretization
from cosim.fmi.build import build_native_fmus
from cosim.thesis.experiments import controller_start_values
from cosim.thesis.native import continuous_controller_fmu
from plant_fmu.linearization import linearize

from .fmpy_harness import Extracted

RELATIVE = 1e-10  # see the module docstring
THETA_EQ = (0.0, math.radians(30.0))


@pytest.fixture(scope="module")
def native(tmp_path_factory):
    """PlanarArmLinearC and PolePlacementControllerC (at THETA_EQ) for this machine."""
    out = tmp_path_factory.mktemp("exact_hold")
    paths = build_native_fmus(out, platforms=["linux64"], which=["PlanarArmLinearC"], object_cache=out / "objects")
    paths["PolePlacementControllerC"] = continuous_controller_fmu(out, THETA_EQ)
    return paths


def schedule(seconds, h=5e-4):
    """A refined start (10 us doubling up to h), then steps of h: the master's steps of a transient."""
    steps, t, step = [], 0.0, 1e-5
    while step < h:
        steps.append(step)
        t += step
        step *= 2.0
    steps.append(math.ceil(t / h) * h - t)
    steps += [h] * int(round((seconds - math.ceil(t / h) * h) / h))
    return steps


def drive_controller(path, start_values, inputs, steps, read_before_set=True):
    """u after every step of a controller FMU: each step sets v, y (after reading u, as a Jacobi master)."""
    instance = Extracted(path).instance()
    try:
        fmu = instance.fmu
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        instance.set(**start_values)
        vr_in, vr_u = instance.vr(["v1", "v2", "y1", "y2"]), instance.vr(["u1", "u2"])
        fmu.setReal(vr_in, [float(v) for v in inputs[0]])
        rows = [list(fmu.getReal(vr_u))]
        fmu.exitInitializationMode()
        time = 0.0
        for row, h in zip(inputs[1:], steps):
            fmu.doStep(time, h)
            time += h
            if read_before_set:
                rows.append(list(fmu.getReal(vr_u)))
            fmu.setReal(vr_in, [float(v) for v in row])
            if not read_before_set:
                rows.append(list(fmu.getReal(vr_u)))
        fmu.terminate()
    finally:
        instance.free()
    return np.array(rows)


def test_its_variables_are_pole_placement_controllers(fmu_paths, native):
    """PolePlacementController's names, value references, types, causality and units; the design's
    parameters constants, G/sigma/q calculated; the realisation appended."""
    python, c = (read_model_description(str(p)) for p in (fmu_paths["PolePlacementController"],
                                                            native["PolePlacementControllerC"]))
    shared = len(python.modelVariables)
    assert [(v.name, v.valueReference, v.type, v.unit) for v in c.modelVariables[:shared]] == \
        [(v.name, v.valueReference, v.type, v.unit) for v in python.modelVariables]
    for ours, theirs in zip(c.modelVariables, python.modelVariables):
        if theirs.causality == "parameter" and theirs.type == "Real":
            assert (ours.causality, ours.variability) == ("local", "constant"), ours.name
        else:
            assert ours.causality == theirs.causality, ours.name
    extra = [v.name for v in c.modelVariables[shared:]]
    assert extra[0] == "Ac[1,1]" and extra[-1] == "U[2,8]" and len(extra) == 16 + 16 + 16
    design = controller_start_values(THETA_EQ)
    frozen = {v.name: float(v.start) for v in c.modelVariables if v.name in design}
    assert frozen == pytest.approx(design, rel=0, abs=0)


@pytest.mark.parametrize("orders", [(2, 2), (1, 0), (0, 0), (2, 1)])
@pytest.mark.parametrize("read_before_set", [True, False], ids=["jacobi", "set-then-read"])
def test_the_controller_steps_as_the_python_unit(fmu_paths, native, orders, read_before_set):
    steps = schedule(0.2)
    rng = np.random.default_rng(sum(orders))
    count = len(steps) + 1
    inputs = np.column_stack([
        THETA_EQ[0] + 0.17 + 0.01 * rng.standard_normal(count), THETA_EQ[1] + 0.17 + 0.01 * rng.standard_normal(count),
        THETA_EQ[0] + 0.05 * rng.standard_normal(count), THETA_EQ[1] + 0.05 * rng.standard_normal(count)])
    settings = {"input_extrapolation_order": orders[0], "u_path_extrapolation_order": orders[1]}
    c = drive_controller(native["PolePlacementControllerC"], settings, inputs, steps, read_before_set)
    python = drive_controller(fmu_paths["PolePlacementController"], {**controller_start_values(THETA_EQ), **settings},
                              inputs, steps, read_before_set)
    assert np.max(np.abs(python)) > 1.0  # the inputs move the compensator
    np.testing.assert_allclose(c, python, rtol=0, atol=RELATIVE * np.max(np.abs(python)))


def test_the_arm_steps_as_the_python_unit(fmu_paths, native):
    from .test_planar_arm_c import drive  # noqa: PLC0415 - the arm's driver, shared
    steps = schedule(1.0)
    rng = np.random.default_rng(7)
    inputs = 0.2 * rng.standard_normal((len(steps), 2))
    values = {"theta1_0": 0.4, "theta2_0": 0.9, "input_extrapolation_order": 2, "payload": 0.5}
    c = drive(native["PlanarArmLinearC"], values, inputs, steps)
    python = drive(fmu_paths["PlanarArmLinear"], values, inputs, steps)
    scale = np.max(np.abs(python), axis=0) + 1e-300
    np.testing.assert_allclose(c / scale, python / scale, rtol=0, atol=RELATIVE)


@pytest.mark.parametrize("h", [1e-5, 5e-4, 1e-3])
def test_the_step_maps_are_exact(native, h):
    """scipy's maps (the Python units') and 40-digit arithmetic agree to a few units of roundoff: the
    premise of the bound above. (The C maps are checked through the FMUs' outputs above.)"""
    mpmath.mp.dps = 40
    design = manipulator_design(THETA_EQ[1])
    Ac, Bc, _, _ = (np.asarray(m, dtype=float) for m in design.compensator.state_space())
    A, B, _, _ = linearize(*THETA_EQ)
    for a, b in ((Ac, Bc), (A, B)):
        n, m = b.shape
        size = n + 3 * m
        M = np.zeros((size, size))
        M[:n, :n], M[:n, n:n + m] = a, b
        M[n:n + 2 * m, n + m:] = np.eye(2 * m)
        exact = mpmath.expm(mpmath.matrix((M * h).tolist()))
        E = np.array([[float(exact[i, j]) for j in range(size)] for i in range(n)])
        Phi, Gammas = polynomial_hold_discretization(a, b, h, 2)
        scale = np.max(np.abs(E))
        assert np.max(np.abs(Phi - E[:, :n])) <= 64 * np.finfo(float).eps * scale
        for k, G in enumerate(Gammas):
            exact_k = math.factorial(k) * E[:, n + k * m:n + (k + 1) * m]
            assert np.max(np.abs(G - exact_k)) <= 64 * np.finfo(float).eps * np.max(np.abs(exact_k)) + 1e-300


def test_the_frozen_design_refuses_a_new_value(native):
    instance = Extracted(native["PolePlacementControllerC"]).instance()
    try:
        instance.fmu.setupExperiment(startTime=0.0)
        instance.fmu.enterInitializationMode()
        with pytest.raises(FMICallException) as caught:
            instance.set(theta2_eq=0.0)
        assert caught.value.status == 3  # fmi2Error
        assert any("theta2_eq is a constant of this FMU: its value is 0.5235987755982988 rad" in text
                   for _, text in instance.messages), instance.messages
    finally:
        instance.free()


def test_fmu_state_round_trip_and_a_tampered_step_map_refused(native):
    path = native["PolePlacementControllerC"]
    instance, other = Extracted(path).instance(), Extracted(path).instance()
    try:
        fmu = instance.fmu
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        instance.set(input_extrapolation_order=2, u_path_extrapolation_order=2)
        fmu.exitInitializationMode()
        vr_in, vr_u = instance.vr(["v1", "v2", "y1", "y2"]), instance.vr(["u1", "u2"])
        steps = schedule(0.05)
        time = 0.0
        for k, h in enumerate(steps[:20]):
            fmu.getReal(vr_u)
            fmu.setReal(vr_in, [0.17, 0.69, 0.01 * math.sin(k), THETA_EQ[1] + 0.01 * math.cos(k)])
            fmu.doStep(time, h)
            time += h
        blob = bytes(fmu.serializeFMUstate(fmu.getFMUstate()))

        def continue_from(unit, t):
            out = []
            for k, h in enumerate(steps[20:], start=20):
                out.append(unit.getReal(vr_u))
                unit.setReal(vr_in, [0.17, 0.69, 0.01 * math.sin(k), THETA_EQ[1] + 0.01 * math.cos(k)])
                unit.doStep(t, h)
                t += h
            return np.array(out)

        expected = continue_from(fmu, time)
        state = other.fmu.deSerializeFMUstate(blob)
        other.fmu.setFMUstate(state)
        other.fmu.freeFMUstate(state)
        assert continue_from(other.fmu, time).tobytes() == expected.tobytes()
        # the state carries the step maps it built; the first is that of the first step (10 us): find
        # its Phi[0, 0] = e^(Ac h)[0, 0] among the state's doubles and change its last bit
        design = manipulator_design(THETA_EQ[1])
        Ac, Bc, _, _ = (np.asarray(m, dtype=float) for m in design.compensator.state_space())
        first = polynomial_hold_discretization(Ac, Bc, steps[0], 2)[0][0, 0]
        phi = np.frombuffer(blob[: len(blob) // 8 * 8], dtype=np.float64)
        index = int(np.argmin(np.abs(phi - first)))
        assert abs(phi[index] - first) <= 1e-14 * abs(first)
        tampered = bytearray(blob)
        tampered[8 * index:8 * index + 8] = np.float64(np.nextafter(phi[index], 2.0)).tobytes()
        with pytest.raises(FMICallException):
            other.fmu.deSerializeFMUstate(bytes(tampered))
        assert "corrupt" in other.messages[-1][1], other.messages[-1]
    finally:
        instance.free()
        other.free()
