"""cosim.fmi.build: deterministic archives, the bundled packages, name checking."""
import hashlib
import zipfile

import pytest

from cosim.fmi.build import FMU_NAMES, build_fmus


def test_build_is_deterministic(tmp_path, fmu_paths):
    again = build_fmus(tmp_path / "again", which=["PolePlacementController"])
    assert list(again) == ["PolePlacementController"]
    first = hashlib.sha256(fmu_paths["PolePlacementController"].read_bytes()).hexdigest()
    second = hashlib.sha256(again["PolePlacementController"].read_bytes()).hexdigest()
    assert first == second


@pytest.mark.parametrize("name", FMU_NAMES)
def test_archive_contents(fmu_paths, name):
    with zipfile.ZipFile(fmu_paths[name]) as archive:
        names = archive.namelist()
    assert names == sorted(names)
    assert "modelDescription.xml" in names
    assert f"binaries/linux64/{name}.so" in names
    for required in ("resources/plant_fmu/__init__.py", "resources/controller_fmu/__init__.py",
                     "resources/armcosim_fmi_support.py", "resources/slavemodule.txt"):
        assert required in names
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)


def test_unknown_names_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="'Nope'.*allowed: PlanarArm"):
        build_fmus(tmp_path, which=["Nope"])
