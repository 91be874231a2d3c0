"""cosim.fmi.build: deterministic archives, the bundled packages, name checking."""
import ast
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


@pytest.mark.parametrize("name", FMU_NAMES)
def test_every_module_the_bundle_imports_is_bundled(fmu_paths, name):
    """pythonfmu imports a slave's modules by name from the FMU's resources: each top-level module of
    ours that a bundled source imports (``armcosim_*``, ``plant_fmu``, ``controller_fmu``) must be there."""
    with zipfile.ZipFile(fmu_paths[name]) as archive:
        sources = {n: archive.read(n) for n in archive.namelist() if n.startswith("resources/") and n.endswith(".py")}
    bundled = {n.split("/")[1].removesuffix(".py") for n in sources}
    imported = set()
    for source in sources.values():
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.Import):
                imported.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                imported.add(node.module.split(".")[0])
    ours = {m for m in imported if m.startswith("armcosim_") or m in ("plant_fmu", "controller_fmu")}
    assert "armcosim_fmu_state" in ours  # the scan sees the slaves' imports
    assert ours <= bundled, f"imported but not bundled in {name}: {sorted(ours - bundled)}"


def test_unknown_names_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="'Nope'.*allowed: PlanarArm"):
        build_fmus(tmp_path, which=["Nope"])
