"""The figures' thinning of long time series: what is drawn keeps every extreme of the full series."""
import numpy as np
import pytest

from cosim.thesis.figures import ENVELOPE_BINS, _envelope


@pytest.mark.parametrize("count", [4 * ENVELOPE_BINS + 1, 15001, 65001, 100003])
def test_the_envelope_keeps_the_extremes_of_every_bin_and_only_samples(count):
    rng = np.random.default_rng(count)
    time = np.linspace(0.0, 15.0, count)
    values = np.cumsum(rng.standard_normal(count)) + 50.0 * (time > 1.0)  # a walk with a step
    kept_time, kept = _envelope(time, values)
    assert len(kept) <= 4 * ENVELOPE_BINS
    index = np.searchsorted(time, kept_time)
    np.testing.assert_array_equal(time[index], kept_time)  # samples of the series, in order
    np.testing.assert_array_equal(values[index], kept)
    assert np.all(np.diff(index) > 0)
    assert index[0] == 0 and index[-1] == count - 1
    # between two consecutive kept samples the full series never leaves their bin's range: each
    # bin's smallest and largest sample is kept, so the drawn line spans every sample of the bin
    width = -(-count // ENVELOPE_BINS)
    for start in range(0, count, width):
        block = values[start: start + width]
        in_block = kept[(index >= start) & (index < start + width)]
        assert in_block.min() == block.min() and in_block.max() == block.max()


def test_a_short_series_is_drawn_as_it_is():
    time = np.linspace(0.0, 1.0, 4 * ENVELOPE_BINS)
    values = np.sin(time)
    kept_time, kept = _envelope(time, values)
    assert kept_time is not None and len(kept) == len(values)
    np.testing.assert_array_equal(kept, values)
