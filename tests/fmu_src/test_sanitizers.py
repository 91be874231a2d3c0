"""The C layer and each model under AddressSanitizer and UndefinedBehaviorSanitizer.

tests/fmu_src/c/sanitize_driver.c calls every FMI 2.0 path (initialisation, steps, Model Exchange,
FMU states, garbage and truncated states, refused values, reset) of a native FMU's own sources/,
compiled with gcc -fsanitize=address,undefined; any invalid access or undefined operation aborts it.
"""
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest

DRIVER = Path(__file__).parent / "c" / "sanitize_driver.c"


@pytest.mark.parametrize("name", ["PlanarArmC", "DigitalPolePlacementControllerC"])
def test_no_memory_error_nor_undefined_behaviour(native_fmu_paths, name, tmp_path):
    compiler = shutil.which("gcc")
    if compiler is None:
        pytest.skip("gcc is not installed")
    with zipfile.ZipFile(native_fmu_paths[name]) as archive:
        for entry in archive.namelist():
            if entry.startswith("sources/"):
                (tmp_path / Path(entry).name).write_bytes(archive.read(entry))
    sources = [str(p) for p in sorted(tmp_path.glob("*.c"))] + [str(DRIVER)]
    program = tmp_path / "driver"
    build = subprocess.run(
        [compiler, "-std=c99", "-g", "-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
         "-fno-omit-frame-pointer", "-Wall", "-Wextra", "-Werror", f"-I{tmp_path}",
         f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-o", str(program), *sources, "-lm"],
        capture_output=True, text=True, check=False)
    if build.returncode != 0 and "sanitizer" in build.stderr.lower() and "cannot find" in build.stderr.lower():
        pytest.skip(f"the sanitizer runtimes are not installed: {build.stderr.strip()}")
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(program)], capture_output=True, text=True, check=False, timeout=120,
                         env={"ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS": "print_stacktrace=1"})
    assert run.returncode == 0, run.stdout + run.stderr
    assert "0 failures" in run.stdout
