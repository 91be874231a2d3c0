"""PolePlacementController against the compensator integrated by an independent reference."""
import math

import numpy as np
import scipy.linalg

from controller_fmu import THESIS_POLES, manipulator_design
from controller_fmu.reduced_order import fourth_order_design

EQ = (0.2, 0.5)
V = (0.2 + math.radians(10.0), 0.5 - math.radians(5.0))


class Reference:
    """The compensator of manipulator_design, stepped with Phi = e^(A h) and the series
    Gamma_0 = sum_k A^k h^(k+1)/(k+1)! B, Gamma_1 = sum_k A^k h^(k+2)/(k+2)! B.

    The series, not the closed forms A^-1 (Phi - I) B and A^-2 (Phi - I - A h) B: with ||A h|| ~ 0.01,
    Phi - I - A h is 1e-5 of Phi, and the closed form of Gamma_1 kept only 8 digits (7.8e-9 relative
    at h = 0.5 ms, the size of the 1e-8 the tests allow); the series' terms fall by ||A h|| each and
    carry no cancellation."""

    def __init__(self, theta2_eq, h, **design_kwargs):
        self.design = manipulator_design(theta2_eq, **design_kwargs)
        Ac, Bc, Cc, Dc = (np.asarray(m, dtype=float) for m in self.design.compensator.state_space())
        assert np.linalg.norm(Ac * h, 2) < 0.1  # the series converges fast and without cancellation
        self.Phi = scipy.linalg.expm(Ac * h)
        self.G0, self.G1 = np.zeros_like(Bc), np.zeros_like(Bc)
        term = Bc * h  # A^k h^(k+1) / (k+1)! B
        for k in range(1, 30):
            self.G0 += term
            self.G1 += term * h / (k + 1)
            term = Ac @ term * h / (k + 1)
        self.Cc, self.Du, self.Dy = Cc, Dc[:, :2], Dc[:, 2:]
        self.G = self.design.G
        self.h = h
        self.x = np.zeros(4)

    def output(self, v, y):
        rhs = self.G @ (np.asarray(v) - EQ) + self.Cc @ self.x + self.Dy @ (np.asarray(y) - EQ)
        return np.linalg.solve(np.eye(2) - self.Du, rhs)

    def advance(self, u, y, du=(0.0, 0.0), dy=(0.0, 0.0)):
        """Held u, y (plus slopes du, dy in 1/s for linear extrapolation)."""
        w = np.concatenate([u, np.asarray(y) - EQ])
        dw = np.concatenate([du, dy])
        self.x = self.Phi @ self.x + self.G0 @ w + self.G1 @ dw


def y_signal(t):
    return (EQ[0] + 0.01 * math.sin(4.0 * t) + 0.002 * t, EQ[1] - 0.008 * math.cos(3.0 * t))


def _controller(new_instance, **values):
    return new_instance("PolePlacementController").initialize(theta1_eq=EQ[0], theta2_eq=EQ[1], **values)


def test_calculated_parameters_equal_the_design(new_instance):
    c = _controller(new_instance)
    design = manipulator_design(EQ[1])
    g = c.get_reals(["g11", "g12", "g21", "g22"])
    assert g == [float(v) for v in np.ravel(design.G)]
    assert c.get_reals([f"sigma{k}" for k in range(36)]) == [float(s) for s in design.sigma]
    assert c.get_reals([f"q{k}" for k in range(4)]) == [float(q) for q in design.q]


def test_design_order_4_is_the_design_on_the_fourth_order_model(new_instance):
    """p3, p6 (the real poles) are not used; the rest of the parameters as for the thesis' design."""
    c = _controller(new_instance, design_order=4, p3_re=-123.0, p6_re=-456.0)
    design = fourth_order_design(EQ[1], poles=[THESIS_POLES[k] for k in (0, 1, 3, 4)])
    assert c.get_reals(["g11", "g12", "g21", "g22"]) == [float(v) for v in np.ravel(design.G)]
    assert c.get_reals([f"sigma{k}" for k in range(36)]) == [float(s) for s in design.sigma]
    assert c.get_reals([f"q{k}" for k in range(4)]) == [float(q) for q in design.q]


def test_calculated_parameters_are_available_in_initialization_mode(new_instance):
    c = new_instance("PolePlacementController")
    c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    c.set(theta2_eq=1.2, kv=0.684)
    design = manipulator_design(1.2, kv=0.684)
    assert c.get("g11") == float(design.G[0, 0])
    c.fmu.exitInitializationMode()
    assert c.get("sigma5") == float(design.sigma[5])


def _relative_error(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def test_held_inputs_gauss_seidel(new_instance):
    """set v, y at t; read u (reflects the new y); doStep with u and y held."""
    h = 2.5e-4
    ref = Reference(EQ[1], h)
    c = _controller(new_instance)
    fmu_u, ref_u = [], []
    for k in range(2000):
        t = k * h
        y = y_signal(t)
        c.set(v1=V[0], v2=V[1], y1=y[0], y2=y[1])
        fmu_u.append(c.get_reals(["u1", "u2"]))
        u = ref.output(V, y)
        ref_u.append(u)
        c.step(t, h)
        ref.advance(u, y)
    assert _relative_error(fmu_u, ref_u) < 1e-8
    assert np.max(np.abs(ref_u)) > 0.1  # a non-trivial test signal


def test_output_follows_inputs_set_since_the_last_step(new_instance):
    h = 1e-3
    ref = Reference(EQ[1], h)
    c = _controller(new_instance, v1=V[0], v2=V[1], y1=EQ[0], y2=EQ[1])
    u0 = c.get_reals(["u1", "u2"])
    np.testing.assert_allclose(u0, ref.output(V, EQ), rtol=1e-12)
    c.set(y1=EQ[0] + 0.01)
    u1 = c.get_reals(["u1", "u2"])
    np.testing.assert_allclose(u1, ref.output(V, (EQ[0] + 0.01, EQ[1])), rtol=1e-12)
    assert u1 != u0
    c.step(0.0, h)
    # before the first doStep (initialisation: a master may iterate the exchange) the last u read
    # is the one the plant starts with
    ref.advance(np.asarray(u1), (EQ[0] + 0.01, EQ[1]))
    # held y (order 0): the output at t + h uses y(t)
    np.testing.assert_allclose(c.get_reals(["u1", "u2"]), ref.output(V, (EQ[0] + 0.01, EQ[1])), rtol=1e-8, atol=1e-12)


def test_after_a_step_the_first_u_read_feeds_the_u_path(new_instance):
    """A Jacobi master passes on the first u it reads after doStep; Ecos then sets y and reads u
    again. That second value never reaches the plant, so the K(s)u path must ignore it."""
    h = 1e-3
    runs = []
    for reread in (False, True):
        ref = Reference(EQ[1], h)
        c = _controller(new_instance, v1=V[0], v2=V[1], y1=EQ[0], y2=EQ[1])
        u = c.get_reals(["u1", "u2"])
        c.step(0.0, h)
        ref.advance(np.asarray(u), EQ)
        first = c.get_reals(["u1", "u2"])  # the u the plant receives
        c.set(y1=EQ[0] + 0.02)
        if reread:
            assert c.get_reals(["u1", "u2"]) != first  # reflects the new y, but is not passed on
        c.step(h, h)
        ref.advance(np.asarray(first), (EQ[0] + 0.02, EQ[1]))
        runs.append(c.get_reals(["u1", "u2"]))
        np.testing.assert_allclose(runs[-1], ref.output(V, (EQ[0] + 0.02, EQ[1])), rtol=1e-8, atol=1e-12)
    assert runs[0] == runs[1]


def test_jacobi_with_linear_extrapolation(new_instance):
    """FMI 2.0 Jacobi order: read u at t (computed with y extrapolated to t), then set y(t), doStep.

    The K(s)u path must use the u that was read (that is what the plant received), and u and y are
    extrapolated linearly from the last two communication points."""
    h = 5e-4
    ref = Reference(EQ[1], h)
    y0 = y_signal(0.0)
    c = _controller(new_instance, v1=V[0], v2=V[1], y1=y0[0], y2=y0[1],
                    input_extrapolation_order=1, u_path_extrapolation_order=1)
    fmu_u, ref_u = [], []
    y_ext = np.array(y0)
    previous = None
    for k in range(1500):
        t = k * h
        u_read = c.get_reals(["u1", "u2"])
        u = ref.output(V, y_ext)
        fmu_u.append(u_read)
        ref_u.append(u)
        y = np.array(y_signal(t))
        c.set(y1=y[0], y2=y[1])
        c.step(t, h)
        if previous is None:
            du = dy = np.zeros(2)
        else:
            du, dy = (u - previous[0]) / h, (y - previous[1]) / h
        ref.advance(u, y, du, dy)
        y_ext = y + dy * h
        previous = (u, y)
    assert _relative_error(fmu_u, ref_u) < 1e-8


def test_quadratic_extrapolation_of_y_through_three_points(new_instance):
    """Order 2 on y: the output right after a step uses the parabola through the last three y."""
    h = 1e-3
    c = _controller(new_instance, v1=EQ[0], v2=EQ[1], input_extrapolation_order=2)
    design = manipulator_design(EQ[1])
    Dy = np.asarray(design.compensator.state_space()[3])[:, 2:]
    ys = [EQ[0] + 0.01 * k * k for k in range(4)]  # a parabola in t
    for k in range(3):
        c.set(y1=ys[k], y2=EQ[1])
        c.step(k * h, h)
    after_step = np.array(c.get_reals(["u1", "u2"]))
    c.set(y1=ys[3], y2=EQ[1])
    with_y = np.array(c.get_reals(["u1", "u2"]))
    # the extrapolated parabola hits the next sample exactly: reading before or after the set agrees
    np.testing.assert_allclose(after_step, with_y, rtol=1e-9)
    c.set(y1=ys[3] + 0.001)
    np.testing.assert_allclose(np.array(c.get_reals(["u1", "u2"])) - with_y, Dy[:, 0] * 0.001, rtol=1e-9)


def test_discretization_cache_handles_varying_steps(new_instance):
    c = _controller(new_instance, v1=V[0], v2=V[1], y1=EQ[0], y2=EQ[1])
    ref = Reference(EQ[1], 1e-3)
    ref_small = Reference(EQ[1], 5e-4)
    t = 0.0
    for h, r in ((1e-3, ref), (5e-4, ref_small), (1e-3, ref)):
        u = np.array(c.get_reals(["u1", "u2"]))
        c.step(t, h)
        t += h
        r.advance(u, EQ)
        ref.x = ref_small.x = r.x
    np.testing.assert_allclose(c.get_reals(["u1", "u2"]), ref.output(V, EQ), rtol=1e-9)
