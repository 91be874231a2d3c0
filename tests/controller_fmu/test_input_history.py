"""controller_fmu.input_history: the FMUs' input extrapolation through their last communication points."""
import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from controller_fmu.discretization import InvalidDiscretizationError
from controller_fmu.input_history import InputHistory


@pytest.mark.parametrize("order", [0, 1, 2])
def test_input_history_is_the_interpolating_polynomial(order, channels=2):
    rng = np.random.default_rng(order * 10 + channels)
    history = InputHistory(channels, order)
    times = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 8))
    samples = rng.normal(size=(8, channels))
    for k, t in enumerate(times):
        coefficients = history.push_coefficients(float(t), tuple(samples[k]))
        first = max(0, k - order)
        taus = times[first : k + 1] - t
        degree = len(taus) - 1
        assert len(coefficients) == channels * (degree + 1)
        got = np.array(coefficients).reshape(degree + 1, channels)
        for i in range(channels):
            expected = P.polyfit(taus, samples[first : k + 1, i], degree) if degree else samples[k : k + 1, i]
            np.testing.assert_allclose(got[:, i], expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(expected)))
        tau = 7e-4
        np.testing.assert_allclose(
            history.evaluate(coefficients, tau), [P.polyval(tau, got[:, i]) for i in range(channels)], rtol=1e-12)


def test_input_history_holds_pairs_only():
    with pytest.raises(InvalidDiscretizationError, match="pair"):
        InputHistory(3, 1)


def test_the_fmus_history_and_the_coupling_analysis_extrapolate_alike():
    """Both come from controller_fmu.discretization.extrapolation_coefficients; checked here at run
    time, for equal steps h, against the weights the coupling analysis uses."""
    from cosim.analysis.coupling import extrapolation_weights

    h = 2.5e-4
    rng = np.random.default_rng(7)
    samples = rng.normal(size=(3, 2))
    for order in (0, 1, 2):
        history = InputHistory(2, order)
        for k in range(3):
            coefficients = history.push_coefficients(k * h, tuple(samples[k]))
        newest_first = samples[::-1]
        expected = extrapolation_weights(order, h) @ newest_first
        np.testing.assert_allclose(np.array(coefficients).reshape(order + 1, 2), expected, rtol=1e-12, atol=1e-9)


def test_input_history_state_round_trip():
    a = InputHistory(2, 2)
    for t, v in ((0.0, (1.0, 2.0)), (1e-3, (1.5, 2.5)), (2e-3, (1.7, 2.0))):
        a.push(t, v)
    b = InputHistory(2, 2)
    b.restore(a.to_json())
    assert b.coefficients() == a.coefficients()


def test_repeated_time_replaces_the_newest_point():
    history = InputHistory(2, 1)
    history.push(0.0, (1.0, 1.0))
    history.push(1e-3, (2.0, 2.0))
    history.push(1e-3, (3.0, 3.0))
    assert history.times == [1e-3, 0.0] and history.values[0] == (3.0, 3.0)


def test_an_order_other_than_hold_linear_quadratic_is_refused_by_name():
    with pytest.raises(InvalidDiscretizationError, match=r"order must be 0 \(hold\), 1 \(linear\) or 2 \(quadratic\); got 3"):
        InputHistory(2, 3)
    with pytest.raises(InvalidDiscretizationError, match="push a point first"):
        InputHistory(2, 1).coefficients()
