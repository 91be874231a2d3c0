"""cosim.analysis.coupling: the extrapolation weights and the settings (the stability analysis
itself is tested against the FMUs in tests/cosim/thesis/test_experiments.py)."""
import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from cosim.analysis.coupling import CouplingSetting, extrapolation_weights
from cosim.errors import InputError


@pytest.mark.parametrize("order", [0, 1, 2])
@pytest.mark.parametrize("h", [1e-4, 5e-4, 2e-3])
def test_weights_give_the_interpolating_polynomial(order, h):
    rng = np.random.default_rng(3)
    values = rng.normal(size=3)  # w_k, w_(k-1), w_(k-2)
    taus = np.array([0.0, -h, -2.0 * h])[: order + 1]
    expected = P.polyfit(taus, values[: order + 1], order) if order else values[:1]
    np.testing.assert_allclose(extrapolation_weights(order, h) @ values, expected, rtol=1e-9)


def test_bad_settings_are_named():
    with pytest.raises(InputError, match="order must be 0, 1 or 2"):
        extrapolation_weights(3, 1e-3)
    with pytest.raises(InputError, match="h must be a positive"):
        extrapolation_weights(1, -1e-3)
    with pytest.raises(InputError, match="u_path extrapolation order"):
        CouplingSetting(2, 2, 5)
