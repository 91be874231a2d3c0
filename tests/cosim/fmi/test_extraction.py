"""One extraction per version of an FMU file: shared by its instances, extracted afresh when the file is
rebuilt, kept while an instance uses it, removed at process exit; an FMU's own folder where FMI asks it."""
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from cosim.errors import CoSimulationError
from cosim.fmi import extraction
from cosim.fmi.adapter import FmuInstance, RealAccessor
from cosim.fmi.extraction import shared_extractions
from cosim.fmi.identity import file_version


def _copy(fmu, folder, name="plant.fmu"):
    """A copy of an FMU at a path of this test's own (the registry is the process')."""
    folder.mkdir(parents=True, exist_ok=True)
    return Path(shutil.copy(fmu, folder / name))


def _rewrite(fmu, change):
    """Rewrite the archive at the same path, ``change(name, data) -> data`` per entry, plus a marker entry;
    the file's modification time moved on so that its version differs on any file system."""
    with zipfile.ZipFile(fmu) as archive:
        entries = [(info.filename, archive.read(info.filename)) for info in archive.infolist()]
    status = fmu.stat()
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries:
            archive.writestr(name, change(name, data))
        archive.writestr("resources/rebuilt.txt", "rebuilt")
    os.utime(fmu, ns=(status.st_atime_ns, status.st_mtime_ns + 10**9))


def test_the_instances_of_a_file_share_one_extraction_that_outlives_them(tiny_fmus, tmp_path):
    fmu = _copy(tiny_fmus["plant"], tmp_path)
    first, second = FmuInstance("first", fmu), FmuInstance("second", fmu)
    folder = first._extraction.folder
    assert second._extraction is first._extraction and folder.is_dir()
    assert shared_extractions()[file_version(fmu)] == 2
    first.free()
    second.free()
    assert folder.is_dir() and shared_extractions()[file_version(fmu)] == 0  # kept for the next instance
    third = FmuInstance("third", fmu)
    try:
        assert third._extraction.folder == folder
    finally:
        third.free()


def test_a_rebuilt_fmu_at_the_same_path_gets_a_fresh_extraction(tiny_fmus, tmp_path):
    """The old version's extraction stays as long as an instance of it lives, then goes."""
    fmu = _copy(tiny_fmus["plant"], tmp_path)
    old = FmuInstance("old", fmu)
    old_folder = old._extraction.folder
    _rewrite(fmu, lambda name, data: data)
    new = FmuInstance("new", fmu)
    try:
        assert new._extraction.folder != old_folder
        assert (new._extraction.folder / "resources" / "rebuilt.txt").read_text() == "rebuilt"
        assert not (old_folder / "resources" / "rebuilt.txt").exists() and old_folder.is_dir()
        old.instantiate()  # the old version still works
        old.free()
        assert not old_folder.exists()  # its file changed: not kept once idle
        assert list(shared_extractions()).count(file_version(fmu)) == 1
    finally:
        new.free()


def test_an_fmu_that_can_be_instantiated_only_once_per_process_gets_a_folder_per_instance(tiny_fmus, tmp_path):
    fmu = _copy(tiny_fmus["plant"], tmp_path)
    _rewrite(fmu, lambda name, data: data.replace(b'canBeInstantiatedOnlyOncePerProcess="false"',
                                                  b'canBeInstantiatedOnlyOncePerProcess="true"')
             if name == "modelDescription.xml" else data)
    units = [FmuInstance(f"plant{i}", fmu) for i in range(2)]
    folders = [unit._extraction.folder for unit in units]
    try:
        assert units[0].description.coSimulation.canBeInstantiatedOnlyOncePerProcess
        assert folders[0] != folders[1] and not any(unit._extraction.shared for unit in units)
        assert file_version(fmu) not in shared_extractions()
    finally:
        for unit in units:
            unit.free()
    assert not any(folder.exists() for folder in folders)


def test_an_explicit_directory_is_the_instances_own_and_stays(tiny_fmus, tmp_path):
    unit = FmuInstance("plant", tiny_fmus["plant"], directory=tmp_path / "here")
    assert unit._extraction.folder == tmp_path / "here" and not unit._extraction.shared
    unit.instantiate()
    unit.free()
    assert (tmp_path / "here" / "modelDescription.xml").is_file()


def test_after_fmi2fatal_new_instances_get_a_new_extraction(tiny_fmus, tmp_path):
    """pythonfmu turns the slave's exception (a value reference it does not have) into fmi2Fatal: that
    extraction is retired, the next instance extracts and loads afresh."""
    fmu = _copy(tiny_fmus["plant"], tmp_path)
    broken, other = FmuInstance("broken", fmu), FmuInstance("other", fmu)
    retired = broken._extraction.folder
    broken.instantiate()
    with pytest.raises(CoSimulationError, match="fmi2Fatal"):
        broken.set_reals(RealAccessor(["nothing"], [999]))
    broken.free()
    fresh = FmuInstance("fresh", fmu)
    try:
        assert fresh._extraction.folder != retired
        assert retired.is_dir()  # `other` still uses it
        other.free()
        assert not retired.exists()
        fresh.instantiate()
    finally:
        fresh.free()


def test_idle_extractions_beyond_the_limit_are_removed_least_recently_used_first(tiny_fmus, tmp_path, monkeypatch):
    monkeypatch.setattr(extraction, "IDLE_LIMIT", 1)
    folders = []
    for k in range(3):
        unit = FmuInstance("plant", _copy(tiny_fmus["plant"], tmp_path / str(k)))
        folders.append(unit._extraction.folder)
        unit.free()
    assert [folder.exists() for folder in folders] == [False, False, True]


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="reads the process' memory map (Linux)")
def test_the_library_is_unloaded_when_its_extraction_goes(native_fmu_paths, tmp_path):
    """Every instance's reference to the library is released (instantiated or not, freed twice): once
    the extraction goes (its file changed), nothing of it is mapped. PlanarArmC: a C library that
    dlclose unloads."""
    fmu = _copy(native_fmu_paths["PlanarArmC"], tmp_path, "PlanarArmC.fmu")
    units = [FmuInstance(f"arm{i}", fmu) for i in range(3)]
    units[0].instantiate()
    units[1].instantiate()
    folder = units[0]._extraction.folder
    assert str(folder) in Path("/proc/self/maps").read_text()
    os.utime(fmu, ns=(fmu.stat().st_atime_ns, fmu.stat().st_mtime_ns + 10**9))
    for unit in (units[2], units[0], units[1], units[0]):
        unit.free()
    assert not folder.exists()
    assert str(folder) not in Path("/proc/self/maps").read_text()


def test_the_shared_folders_go_at_process_exit(tiny_fmus, tmp_path):
    """Also the folder of an instance that was never freed."""
    code = ("import sys\nfrom cosim.fmi.adapter import FmuInstance\n"
            "kept = FmuInstance('kept', sys.argv[1]); kept.instantiate()\n"
            "freed = FmuInstance('freed', sys.argv[2]); freed.instantiate(); freed.free()\n"
            "print(kept._extraction.folder); print(freed._extraction.folder)\n")
    fmus = [_copy(tiny_fmus["plant"], tmp_path, name) for name in ("a.fmu", "b.fmu")]
    result = subprocess.run([sys.executable, "-c", code, *map(str, fmus)], capture_output=True, text=True,
                            timeout=120, cwd=Path(__file__).resolve().parents[3])
    assert result.returncode == 0, result.stderr
    folders = [Path(line) for line in result.stdout.split()]
    assert len(folders) == 2 and not any(folder.exists() for folder in folders)
