"""controller_fmu.step_map_cache: step maps per canonical step."""
from controller_fmu.step_map_cache import StepMapCache, canonical_step


def test_canonical_step_and_cache_aliasing():
    assert canonical_step(2.5e-4) == 2.5e-4
    jittered = (0.1 + 2.5e-4) - 0.1
    assert jittered != 2.5e-4 and canonical_step(jittered) == 2.5e-4
    built = []
    cache = StepMapCache(lambda h, n: built.append((h, n)) or (h, n), size=8)
    assert cache.get((jittered, 2)) == (2.5e-4, 2)
    assert cache.get((2.5e-4, 2)) == (2.5e-4, 2)
    assert cache.maps.get((jittered, 2)) == (2.5e-4, 2)
    assert built == [(2.5e-4, 2)]
    for k in range(20):
        cache.get((1e-3 * (k + 1), 0))
    assert len(cache.maps) <= 8
