"""controller_fmu.poles: validation of pole sets and their exact conjugate pairs."""
import numpy as np
import pytest

from controller_fmu import InvalidPoleSetError
from controller_fmu.poles import CONJUGATE_TOLERANCE, exact_conjugates, validate_pole_set


def test_pairs_become_exact_conjugates_and_real_poles_real():
    rng = np.random.default_rng(5)
    pair = complex(-rng.uniform(1, 3), rng.uniform(0.5, 2))
    nudged = pair.conjugate() * (1 + 1e-12 * (1 + 1j))  # a partner off in its last digits
    poles = [-4.0, pair, -0.5 + 1e-14j, nudged]
    assert poles[1] != np.conj(poles[3])
    exact = exact_conjugates(poles)
    # the order is kept; each pair is (c, conj c) with c the mean of the pole and its partner's conjugate
    assert exact[0] == -4.0 and exact[3] == -0.5
    assert exact[1] == np.conj(exact[2]) and abs(exact[1] - pair) < 1e-11
    assert exact[3].imag == 0.0
    assert validate_pole_set(exact, 4).size == 4


def test_a_pole_without_its_conjugate_is_refused():
    with pytest.raises(InvalidPoleSetError, match=r"no conjugate for -1\+1j"):
        exact_conjugates([-1 + 1j, -2.0])
    # the same tolerance as the validator's: a partner just outside it is no partner
    far = -1 - (1 + 10 * CONJUGATE_TOLERANCE) * 1j
    with pytest.raises(InvalidPoleSetError):
        exact_conjugates([-1 + 1j, far])
    with pytest.raises(InvalidPoleSetError, match="self-conjugate"):
        validate_pole_set([-1 + 1j, far], 2)
