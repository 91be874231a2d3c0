"""fmu_src/armcosim_bundle.py: the GUID of an unpacked FMU and the check that imported modules are the
bundled copies (on folders laid out as pythonfmu unpacks an FMU)."""
import importlib.util
import sys

import pytest

from fmu_src import armcosim_bundle as bundle


@pytest.fixture
def unpacked(tmp_path):
    """An unpacked FMU: modelDescription.xml beside resources/ with a module and a package."""
    (tmp_path / "modelDescription.xml").write_text('<fmiModelDescription fmiVersion="2.0" guid="{abc}"/>')
    resources = tmp_path / "resources"
    (resources / "armcosim_test_package").mkdir(parents=True)
    (resources / "armcosim_test_package" / "__init__.py").write_text("X = 1\n")
    (resources / "armcosim_test_module.py").write_text("Y = 2\n")
    (resources / "slavemodule.txt").write_text("armcosim_test_module\n")
    return resources


def _import_as(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules[name] = module
    return module


def test_guid_and_sources_of_an_unpacked_fmu(unpacked):
    assert bundle.fmu_guid(unpacked) == "{abc}"
    assert bundle.fmu_guid(unpacked.parent / "no_fmu" / "resources") is None and bundle.fmu_guid(None) is None
    assert bundle.bundled_module_names(unpacked) == ["armcosim_test_module", "armcosim_test_package"]
    assert [relative for relative, _ in bundle.bundled_source_files(unpacked)] == [
        "armcosim_test_module.py", "armcosim_test_package/__init__.py"]


def test_a_module_imported_from_elsewhere_with_other_code_is_named(unpacked, tmp_path_factory):
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    (elsewhere / "armcosim_test_module.py").write_text("Y = 3\n")  # differs from the bundled copy
    try:
        _import_as("armcosim_test_module", elsewhere / "armcosim_test_module.py")
        warnings = bundle.bundle_warnings(unpacked)
        assert len(warnings) == 1
        assert "module armcosim_test_module was imported from" in warnings[0] and "differs" in warnings[0]
    finally:
        sys.modules.pop("armcosim_test_module", None)


def test_the_bundled_copy_or_an_equal_one_gives_no_warning(unpacked, tmp_path_factory):
    elsewhere = tmp_path_factory.mktemp("equal")
    (elsewhere / "armcosim_test_module.py").write_text("Y = 2\n")
    try:
        _import_as("armcosim_test_module", elsewhere / "armcosim_test_module.py")
        assert bundle.bundle_warnings(unpacked) == []
        assert bundle.bundle_warnings(None) == []
    finally:
        sys.modules.pop("armcosim_test_module", None)
