"""Step maps cached per communication step, keyed by a canonical step so that results depend on h only.

An FMU that integrates exactly (:func:`controller_fmu.discretization.polynomial_hold_discretization`)
needs its step map -- a matrix exponential -- for every communication step size it is asked for;
masters use one or a few. :class:`StepMapCache` computes each map once, for the step rounded by
:func:`canonical_step`: masters often compute h as a difference of communication points, so the
"same" step arrives with different last bits, and without the rounding the map used (and so the
result) would depend on which of them came first, which would break the bit-identical replay of a
restored FMU state.
"""
from __future__ import annotations

__all__ = ["StepMapCache", "canonical_step"]


def canonical_step(h):
    """``h`` rounded to 12 significant digits: the step a cached step map is computed for.

    Every ``h`` within a relative 1e-12 or so of a round step maps to that step, so the cache stays
    small and the result depends on ``h`` only, never on what the cache held before.

    Examples
    --------
    >>> jittered = (0.1 + 2.5e-4) - 0.1
    >>> jittered == 2.5e-4, canonical_step(jittered) == 2.5e-4
    (False, True)
    """
    return float(f"{h:.12g}")


class StepMapCache:
    """Step maps (e.g. rows of an exact discretisation) per ``(h, *rest)``, built on first use.

    Parameters
    ----------
    build : callable
        ``build(h_canonical, *rest)`` computes the map for a key.
    size : int
        At this many entries the cache starts afresh.

    Examples
    --------
    >>> built = []
    >>> cache = StepMapCache(lambda h, order: built.append(h) or (h, order))
    >>> cache.get(((0.1 + 2.5e-4) - 0.1, 2)), cache.get((2.5e-4, 2)), built
    ((0.00025, 2), (0.00025, 2), [0.00025])
    """

    __slots__ = ("maps", "_build", "_size")

    def __init__(self, build, size=64):
        self.maps = {}
        self._build = build
        self._size = size

    def clear(self):
        """Forget every map (the system they were built for has changed)."""
        self.maps = {}

    def get(self, key):
        """The map for ``key = (h, *rest)``; lookups by the exact ``h`` are aliased to the canonical one.

        The hot path is ``cache.maps.get(key) or cache.get(key)``: a dict lookup for a key seen before.
        """
        maps = self.maps
        found = maps.get(key)
        if found is None:
            canonical = (canonical_step(key[0]),) + tuple(key[1:])
            found = maps.get(canonical)
            if found is None:
                found = self._build(*canonical)
            if len(maps) >= self._size:
                maps.clear()
            maps[canonical] = found
            maps[key] = found
        return found
