"""Random pole sets for the design tests (seeded: every run draws the same)."""


def random_pole_set(rng, count):
    poles = []
    while len(poles) < count:
        if count - len(poles) >= 2 and rng.random() < 0.5:
            pair = complex(-rng.uniform(0.5, 2.0), rng.uniform(0.3, 1.5))
            poles += [pair, pair.conjugate()]
        else:
            poles.append(-rng.uniform(0.5, 2.0))
    return poles
