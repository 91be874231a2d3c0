"""Random plants and pole sets for the design tests (from a seeded generator: every run draws the same)."""
import numpy as np


def random_pole_set(rng, count):
    """``count`` poles in -2 < Re(s) < -0.5, about half of them in conjugate pairs."""
    poles = []
    while len(poles) < count:
        if count - len(poles) >= 2 and rng.random() < 0.5:
            pair = complex(-rng.uniform(0.5, 2.0), rng.uniform(0.3, 1.5))
            poles += [pair, pair.conjugate()]
        else:
            poles.append(-rng.uniform(0.5, 2.0))
    return poles


def random_plant(rng, max_states, max_inputs, max_outputs):
    """A random (A, B, C, D): n <= max_states states, m <= min(max_inputs, n) inputs, p <= max_outputs
    outputs, A scaled to unit size, D nonzero in about a third of the draws."""
    n = int(rng.integers(1, max_states + 1))
    m = int(rng.integers(1, min(max_inputs, n) + 1))
    p = int(rng.integers(1, max_outputs + 1))
    A = rng.normal(size=(n, n)) / np.sqrt(n)
    B, C = rng.normal(size=(n, m)), rng.normal(size=(p, n))
    D = rng.normal(size=(p, m)) if rng.random() < 0.3 else np.zeros((p, m))
    return A, B, C, D
