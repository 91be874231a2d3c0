"""Every native FMU on every FMI platform: the binaries are what they claim (pefile and macholib read
them), export the FMI 2.0 functions and nothing else, the model descriptions are valid for fmpy and
fmu_manipulation_toolbox, and an importer's own build of ``sources/`` (``fmpy compile``) gives the
same results as the shipped binary."""
import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from cosim.fmi.native_fmu import PLATFORMS, check_platforms, universal_mach_o, UnsupportedPlatformError

pefile = pytest.importorskip("pefile")
macholib_macho = pytest.importorskip("macholib.MachO")
macholib_symbols = pytest.importorskip("macholib.SymbolTable")

NATIVE = ("PlanarArmC", "DigitalPolePlacementControllerC")
COMMON = {"fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate", "fmi2FreeInstance",
          "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
          "fmi2Reset", "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal",
          "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
          "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
          "fmi2GetDirectionalDerivative"}
CO_SIMULATION = {"fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep",
                 "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
                 "fmi2GetStringStatus"}
MODEL_EXCHANGE = {"fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
                  "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives",
                  "fmi2GetEventIndicators", "fmi2GetContinuousStates", "fmi2GetNominalsOfContinuousStates"}
CPU_X86_64, CPU_ARM64, MH_DYLIB = 0x01000007, 0x0100000C, 6


def _library(path, platform):
    identifier = read_model_description(str(path)).coSimulation.modelIdentifier
    with zipfile.ZipFile(path) as archive:
        return archive.read(f"binaries/{platform}/{identifier}{PLATFORMS[platform].suffix}")


@pytest.mark.parametrize("name", NATIVE)
def test_the_windows_dll_is_an_x86_64_dll_exporting_fmi2(native_fmu_paths, name):
    library = pefile.PE(data=_library(native_fmu_paths[name], "win64"))
    assert library.FILE_HEADER.Machine == pefile.MACHINE_TYPE["IMAGE_FILE_MACHINE_AMD64"]
    assert library.is_dll() and library.OPTIONAL_HEADER.Magic == 0x20B  # PE32+
    exported = {symbol.name.decode() for symbol in library.DIRECTORY_ENTRY_EXPORT.symbols}
    assert COMMON | CO_SIMULATION | MODEL_EXCHANGE == exported  # the ME functions answer fmi2Error where absent
    imported = {entry.dll.decode().lower() for entry in library.DIRECTORY_ENTRY_IMPORT}
    assert not [dll for dll in imported if "python" in dll], imported


@pytest.mark.parametrize("name", NATIVE)
def test_the_macos_dylib_is_universal_and_exports_fmi2(native_fmu_paths, name, tmp_path):
    path = tmp_path / "library.dylib"
    path.write_bytes(_library(native_fmu_paths[name], "darwin64"))
    library = macholib_macho.MachO(str(path))
    assert library.fat is not None
    assert sorted(header.header.cputype for header in library.headers) == [CPU_X86_64, CPU_ARM64]
    for header in library.headers:
        assert header.header.filetype == MH_DYLIB
        symbols = macholib_symbols.SymbolTable(library, header)
        exported = {name.decode()[1:] for _, name in symbols.extdefsyms}  # Mach-O prefixes '_'
        assert COMMON | CO_SIMULATION | MODEL_EXCHANGE <= exported
        assert exported - (COMMON | CO_SIMULATION | MODEL_EXCHANGE) <= {"_mh_dylib_header", "__dso_handle"}
        assert not [d for _, _, d in header.walkRelocatables() if "python" in str(d).lower()]


@pytest.mark.parametrize("name", NATIVE)
def test_the_linux_library_is_x86_64_elf(native_fmu_paths, name):
    library = _library(native_fmu_paths[name], "linux64")
    assert library[:4] == b"\x7fELF" and library[4] == 2 and int.from_bytes(library[18:20], "little") == 62
    assert b"libpython" not in library and b"Py_Initialize" not in library


def test_universal_mach_o_is_lipos_layout():
    thin = [(CPU_X86_64, 3, b"\xcf\xfa\xed\xfe" + b"a" * 100), (CPU_ARM64, 0, b"\xcf\xfa\xed\xfe" + b"b" * 50)]
    fat = universal_mach_o(thin)
    assert fat[:8] == b"\xca\xfe\xba\xbe\x00\x00\x00\x02"
    for k, (cpu, subtype, data) in enumerate(thin):
        fields = np.frombuffer(fat[8 + 20 * k: 28 + 20 * k], dtype=">i4")
        assert (fields[0], fields[1]) == (cpu, subtype) and fields[4] == 14
        assert fat[fields[2]: fields[2] + fields[3]] == data and fields[2] % (1 << 14) == 0


def test_platform_names_are_checked():
    assert check_platforms(None) == ("linux64", "win64", "darwin64")
    with pytest.raises(UnsupportedPlatformError, match="some of linux64, win64, darwin64; got 'win32'"):
        check_platforms(["linux64", "win32"])


@pytest.mark.parametrize("name", NATIVE + ("ClosedLoopC",))
def test_fmpy_validate_and_fmutool_check_are_clean(native_fmu_paths, name):
    path = str(native_fmu_paths[name])
    completed = subprocess.run([sys.executable, "-m", "fmpy", "validate", path], capture_output=True, text=True,
                               check=False)
    assert completed.returncode == 0 and "No problems found." in completed.stdout, completed.stdout + completed.stderr
    completed = subprocess.run(
        [sys.executable, "-c", "import sys; from fmu_manipulation_toolbox.cli.fmutool import fmutool; sys.exit(fmutool())",
         "-input", path, "-check"], capture_output=True, text=True, check=False)
    report = completed.stdout + completed.stderr
    assert completed.returncode == 0 and "No semantic error" in report, report
    assert not [line for line in report.splitlines() if line.startswith(("ERROR", "WARNING", "CRITICAL"))], report


@pytest.mark.parametrize("name, start_values, outputs", [
    ("PlanarArmC", {"u1": 0.05, "u2": -0.02, "theta2_0": 0.5, "torque_model": 1}, ["theta1", "theta2", "tau1"]),
    ("DigitalPolePlacementControllerC", {"v1": 0.1, "y2": -0.05}, ["u1", "u2"]),
])
def test_fmpy_compile_rebuilds_the_binary_from_sources(native_fmu_paths, name, start_values, outputs, tmp_path):
    """An importer's own build (fmpy's CMake of the SourceFiles, its FMI headers, its flags) from
    sources/ alone. gcc rounds every operation as IEEE double here too (no FMA on baseline x86-64), so
    the results are the same to the last bit; the bound is roundoff for a compiler that contracts."""
    if shutil.which("cmake") is None:
        pytest.skip("fmpy compile needs cmake")
    copy = tmp_path / f"{name}.fmu"
    with zipfile.ZipFile(native_fmu_paths[name]) as source, zipfile.ZipFile(copy, "w") as target:
        for info in source.infolist():
            if not info.filename.startswith("binaries/"):
                target.writestr(info, source.read(info))
    completed = subprocess.run([sys.executable, "-m", "fmpy", "compile", str(copy)], capture_output=True, text=True,
                               check=False)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    runs = [simulate_fmu(str(path), stop_time=0.5, output_interval=1e-3, start_values=start_values, output=outputs)
            for path in (native_fmu_paths[name], copy)]
    for output in outputs:
        scale = np.max(np.abs(runs[0][output]))
        assert scale > 1e-3
        np.testing.assert_allclose(runs[1][output], runs[0][output], rtol=0, atol=1e-12 * scale)
