"""Results as numpy structured arrays (FMPy's style) and CSV files with a header, SI units."""
import csv
from pathlib import Path

import numpy as np

__all__ = ["CsvWriter", "write_csv", "read_csv"]


class CsvWriter:
    """Writes rows as they come (flushing every ``flush_every`` rows): a long run loses nothing.

    Parameters
    ----------
    path : path-like
    columns : sequence of str
        Names of the first values of each row (a row may carry more, which are dropped).
    flush_every : int
    """

    def __init__(self, path, columns, flush_every=100):
        self.path = Path(path)
        self.columns = list(columns)
        self._file = open(self.path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(self.columns)
        self._count = 0
        self._flush_every = flush_every

    def __call__(self, row):
        # what csv.writer writes for numbers (no quoting, "\r\n"), without its per-field dispatch
        self._file.write(",".join(map(repr, map(float, row[: len(self.columns)]))) + "\r\n")
        self._count += 1
        if self._count % self._flush_every == 0:
            self._file.flush()

    def close(self):
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exception):
        self.close()


def write_csv(result, path, columns=None):
    """Write a structured result array as CSV: a header of field names, then one row per sample.

    Returns
    -------
    pathlib.Path
    """
    columns = list(result.dtype.names) if columns is None else list(columns)
    with CsvWriter(path, columns) as writer:
        for row in result[columns].tolist():
            writer(row)
    return Path(path)


def read_csv(path):
    """A CSV written by :func:`write_csv` or :class:`CsvWriter` as a structured array."""
    return np.genfromtxt(path, delimiter=",", names=True)
