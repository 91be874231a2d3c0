"""Run the numerical tests under every BLAS kernel this CPU can run, and with one BLAS thread.

numpy's and scipy's bundled OpenBLAS (DYNAMIC_ARCH) pick their kernels by CPU; each kernel sums in
its own order, so a tolerance that sits just above one machine's roundoff fails on another machine
of the same kind. This script forces each kernel in turn (``OPENBLAS_CORETYPE``) and then one thread
(``OPENBLAS_NUM_THREADS=1``), runs the numerical tests (``tests/controller_fmu``,
``tests/plant_fmu``, ``tests/cosim/analysis``) in a fresh process for each, prints one verdict line
per configuration and exits non-zero if any fails.

Kernels: Prescott (SSE3), Sandybridge (AVX), Haswell and Zen (AVX2), SkylakeX (AVX-512; it dies with
an illegal instruction on a CPU without it), each only where the CPU has what it needs (numpy's
runtime CPU features, or /proc/cpuinfo). The line also names the kernel OpenBLAS reports in effect:
an unbuilt kernel falls back to another (numpy 2.4's OpenBLAS runs Prescott as Katmai, Zen as
Haswell).

Usage, from the repository root::

    python tests/portability.py                 # all configurations
    python tests/portability.py -x -k digital   # extra arguments go to pytest

Not a test module (pytest collects ``test_*.py`` only); it starts pytest itself.
"""
import json
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NUMERICAL_TESTS = ("tests/controller_fmu", "tests/plant_fmu", "tests/cosim/analysis")
#: OpenBLAS kernel name -> the CPU features it needs (numpy's names for them)
KERNELS = {
    "Prescott": ("SSE3",),
    "Sandybridge": ("AVX",),
    "Haswell": ("AVX2", "FMA3"),
    "Zen": ("AVX2", "FMA3"),
    "SkylakeX": ("AVX512_SKX",),
}
#: numpy's feature names -> the /proc/cpuinfo flags that make them (for a numpy without the table)
CPUINFO_FLAGS = {
    "SSE3": ("pni",),
    "AVX": ("avx",),
    "AVX2": ("avx2",),
    "FMA3": ("fma",),
    "AVX512_SKX": ("avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl"),
}
# Printed by a child process started with the configuration's environment: the kernel each
# bundled OpenBLAS (numpy's, scipy's) reports.
_CORENAME_PROBE = r"""
import ctypes, glob, json, os
import numpy, scipy, scipy.linalg
names = {}
for package in (numpy, scipy):
    base = os.path.dirname(package.__file__)
    for folder in (base + ".libs", os.path.join(base, ".dylibs")):
        for path in sorted(glob.glob(os.path.join(folder, "*openblas*"))):
            try:
                library = ctypes.CDLL(path)
            except OSError:
                continue
            for symbol in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename64_", "openblas_get_corename"):
                function = getattr(library, symbol, None)
                if function is not None:
                    function.restype = ctypes.c_char_p
                    names[package.__name__] = function().decode()
                    break
print(json.dumps(names))
"""


def cpu_features():
    """The CPU features numpy detected at run time, or those /proc/cpuinfo lists (Linux)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__
    except ImportError:
        try:
            from numpy.core._multiarray_umath import __cpu_features__
        except ImportError:
            __cpu_features__ = None
    if __cpu_features__:
        return {name for name, present in __cpu_features__.items() if present}
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    flags = set(re.search(r"^flags\s*:(.*)$", text, re.MULTILINE).group(1).split()) if "flags" in text else set()
    return {name for name, needed in CPUINFO_FLAGS.items() if all(flag in flags for flag in needed)}


def configurations(features):
    """(label, environment overrides, skip reason or None) for every configuration."""
    rows = []
    for kernel, needed in KERNELS.items():
        missing = [name for name in needed if name not in features]
        reason = f"the CPU lacks {', '.join(missing)}" if missing else None
        rows.append((f"OPENBLAS_CORETYPE={kernel}", {"OPENBLAS_CORETYPE": kernel}, reason))
    rows.append(("OPENBLAS_NUM_THREADS=1", {"OPENBLAS_NUM_THREADS": "1"}, None))
    return rows


def _environment(overrides):
    environment = {key: value for key, value in os.environ.items() if not key.startswith("OPENBLAS_")}
    environment.update(overrides)
    return environment


def kernels_in_effect(overrides):
    """{"numpy": name, "scipy": name} as the bundled OpenBLAS libraries report them ({} if none)."""
    probe = subprocess.run(
        [sys.executable, "-c", _CORENAME_PROBE], env=_environment(overrides), cwd=ROOT, capture_output=True, text=True
    )
    if probe.returncode != 0:
        return {"error": (probe.stderr.strip().splitlines() or [f"exit {probe.returncode}"])[-1]}
    return json.loads(probe.stdout)


def run_tests(overrides, pytest_arguments):
    """(exit code, counts {"passed": n, ...}, summary line) of pytest on the numerical tests."""
    command = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *NUMERICAL_TESTS, *pytest_arguments]
    result = subprocess.run(command, env=_environment(overrides), cwd=ROOT, capture_output=True, text=True)
    lines = [line for line in result.stdout.splitlines() if line.strip()]
    summary = lines[-1].strip("= ") if lines else result.stderr.strip()[-200:]
    counts = {word: int(number) for number, word in re.findall(r"(\d+) (passed|failed|errors?|skipped|xfailed|xpassed)", summary)}
    failures = [line for line in lines if line.startswith(("FAILED", "ERROR"))]
    return result.returncode, counts, summary, failures


def main(arguments):
    features = cpu_features()
    print(f"CPU features used to choose kernels: {' '.join(sorted(f for f in features if f in CPUINFO_FLAGS)) or 'none found'}")
    failed = False
    for label, overrides, skip in configurations(features):
        if skip:
            print(f"SKIP  {label:30s} {skip}")
            continue
        names = kernels_in_effect(overrides)
        code, counts, summary, failures = run_tests(overrides, arguments)
        verdict = "PASS" if code == 0 else "FAIL"
        failed |= code != 0
        effect = ", ".join(f"{package} {name}" for package, name in names.items()) or "OpenBLAS not found"
        print(f"{verdict}  {label:30s} {summary}  [kernel in effect: {effect}]")
        for line in failures:
            print(f"      {line}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
