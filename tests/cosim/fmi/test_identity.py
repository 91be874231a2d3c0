"""cosim.fmi.identity: the per-file-version cache and the FMU checks it serves."""
import os

import pytest

from cosim.fmi.identity import FileVersionCache, FmuFileError, fmu_identity


def test_cache_computes_once_per_version_of_a_file(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("one")
    cache = FileVersionCache()
    calls = []

    def compute():
        calls.append(path.read_text())
        return path.read_text()

    assert cache.get(path, compute) == "one"
    assert cache.get(path, compute) == "one"
    path.write_text("three")  # another size: another version
    assert cache.get(path, compute) == "three"
    status = path.stat()
    path.write_text("four!")  # the same size, another modification time
    os.utime(path, ns=(status.st_atime_ns, status.st_mtime_ns + 1_000_000))
    assert cache.get(path, compute) == "four!"
    assert calls == ["one", "three", "four!"]


def test_a_missing_file_is_not_cached_and_its_error_is_the_computations(tmp_path):
    path = tmp_path / "missing.fmu"
    cache = FileVersionCache()
    for _ in range(2):
        with pytest.raises(FmuFileError, match="missing.fmu: no such file"):
            cache.get(path, lambda: fmu_identity(path))
