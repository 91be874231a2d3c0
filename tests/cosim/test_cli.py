"""`armcosim design` end to end: table layout, JSON keys, one-line errors."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile

import pytest

from cosim.cli import main


def run(*arguments):
    return subprocess.run(
        [sys.executable, "-m", "cosim", *arguments], capture_output=True, text=True, check=False
    )


def test_design_json_has_the_thesis_numbers(capsys):
    assert main(["design", "--theta1", "0", "--theta2", "0", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) >= {"G", "sigma", "q", "poles"}
    assert len(result["sigma"]) == 36
    assert result["G"][0][0] == pytest.approx(0.5335, rel=5e-3)  # Table V.1
    assert result["sigma"][0] == pytest.approx(-30396.398, rel=5e-3)
    assert result["q"] == pytest.approx([0.825, 3.775, 6.05, 4.1])


def test_design_table_layout(capsys):
    assert main(["design", "--theta2=-45", "--kv", "0.684"]) == 0
    out = capsys.readouterr().out
    assert "theta20 =   -45.00 (deg.)" in out
    assert "g11 =" in out and "sigma35" in out and "p_d6" in out
    assert "23.97" in out  # Table V.5 prints g11 = 23.9755


def test_poles_in_equals_form():
    result = run("design", "--theta2=30", "--poles=-3.2-0.2j,-3.2+0.2j,-900,-3-1j,-3+1j,-800", "--json")
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize(
    "arguments, fragment",
    [
        (["--poles=-3.2-0.2j,-3.2+0.3j,-900,-3-1j,-3+1j,-800"], "self-conjugate"),
        (["--poles=-1,-2,-3"], "expected 6 values, got 3"),
        (["--poles=-1,-2,-3,-4,-5,6"], "negative real part"),
        (["--poles=-1,-2,x,-4,-5,-6"], "--poles: 'x' is not a complex number"),
        (["--observer-poles=-1,-2"], "observer_poles: expected 4 values, got 2"),
        (["--theta2=nan"], "--theta2 needs a finite number"),
    ],
)
def test_bad_input_exits_non_zero_with_one_line(arguments, fragment):
    result = run("design", *arguments)
    assert result.returncode != 0
    assert fragment in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


# -- bad input of the other commands: one line naming the flag, exit 2, nothing started ------------------


def _main(capsys, *arguments):
    """``armcosim ARGUMENTS`` in this process: (exit status, standard error)."""
    try:
        code = main(list(arguments))
    except SystemExit as exit:  # argparse's refusals
        code = exit.code
    return code, capsys.readouterr().err


def _broken_fmus(folder, good):
    """A corrupt .fmu of each kind: random bytes, no modelDescription.xml, broken XML, a truncated zip."""
    folder.mkdir()
    paths = {"random bytes": folder / "random.fmu", "no model description": folder / "empty.fmu",
             "broken XML": folder / "xml.fmu", "truncated zip": folder / "truncated.fmu"}
    paths["random bytes"].write_bytes(bytes(range(256)) * 40)
    with zipfile.ZipFile(paths["no model description"], "w") as archive:
        archive.writestr("resources/readme.txt", "no model description here")
    with zipfile.ZipFile(paths["broken XML"], "w") as archive:
        archive.writestr("modelDescription.xml", "<fmiModelDescription fmiVersion='2.0' guid='x'><CoSim")
    data = good.read_bytes()
    paths["truncated zip"].write_bytes(data[: len(data) // 2])
    return paths


@pytest.mark.parametrize("kind", ["random bytes", "no model description", "broken XML", "truncated zip"])
@pytest.mark.parametrize("flag", ["--plant", "--controller"])
def test_a_corrupt_fmu_is_refused_in_one_line_naming_the_flag_and_the_file(fmu_paths, tmp_path, capsys, flag, kind):
    path = _broken_fmus(tmp_path / "broken", fmu_paths["PlanarArm"])[kind]
    code, stderr = _main(capsys, "simulate", "--step", "10", "--stop-time", "0.1", flag, str(path),
                         "--fmu-dir", str(fmu_paths["PlanarArm"].parent))
    assert code == 2, stderr
    assert f"error: {flag}: {path}" in stderr and len(stderr.strip().splitlines()) == 1


def test_a_corrupt_fmu_in_the_fmu_dir_is_refused(fmu_paths, tmp_path):
    fmu_dir = tmp_path / "fmus"
    shutil.copytree(fmu_paths["PlanarArm"].parent, fmu_dir)
    (fmu_dir / "PolePlacementController.fmu").write_bytes(b"PK\x03\x04 truncated")
    result = run("sweep", "--stop-time", "1", "--out", str(tmp_path / "out"), "--fmu-dir", str(fmu_dir))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert f"--fmu-dir: {fmu_dir / 'PolePlacementController.fmu'}: not a readable FMU archive" in result.stderr
    assert not (tmp_path / "out" / "cases").exists()


@pytest.mark.parametrize(
    "arguments, fragments",
    [
        (["sweep", "--workers", "0"], ["--workers must be a whole number >= 1; got 0"]),
        (["sweep", "--workers=-1", "--stop-time", "0"], ["--workers must be", "--stop-time must be > 0 s; got 0"]),
        (["sweep", "--stop-time=-1"], ["--stop-time must be > 0 s; got -1"]),
        (["sweep", "--stop-time", "nan"], ["--stop-time needs a finite number"]),
        (["sweep", "--stop-time", "inf"], ["--stop-time needs a finite number"]),
        (["sweep", "--theta2=0:1:1e-12"], ["--theta2: 0:1:1e-12 has 1000000000001 values; a sweep takes at most 100000"]),
        (["sweep", "--theta1=0:999:1", "--theta2=0:999:1"], ["the grid has 1000000 cases; a sweep takes at most 100000"]),
        (["sweep", "--controller", "digital", "--comm-step", "3e-4"], ["--comm-step 0.0003 s does not divide"]),
        (["sweep", "--payload=1e9"], ["--payload must be >= 0 kg and at most 81.56 kg"]),
        (["sweep", "--comm-step", "1e-300"], ["--comm-step must be >= 1e-06 s"]),
        (["sweep", "--controller", "digital", "--sample-period", "1e-300"], ["--sample-period must lie in [1e-05, 1] s"]),
        (["envelope", "--workers", "0"], ["--workers must be a whole number >= 1"]),
        (["envelope", "--stop-time", "0", "--theta2=0:1:1e-12"], ["--stop-time must be > 0 s", "1000000000001 values"]),
        (["payload", "--workers=-1"], ["--workers must be a whole number >= 1"]),
        (["payload", "--payload=1e9"], ["--payload must be >= 0 kg and at most 81.56 kg"]),
        (["payload", "--stop-time=-1"], ["--stop-time must be > 0 s"]),
        (["reproduce", "--workers", "0"], ["--workers must be a whole number >= 1"]),
        (["export-c", "--sample-period", "1e-300"], ["--sample-period must lie in [1e-05, 1] s"]),
        (["export-c", "--sample-period", "-1"], ["--sample-period must lie in [1e-05, 1] s"]),
        (["simulate", "--step", "10", "--comm-step", "1e-300"], ["--comm-step must be >= 1e-06 s"]),
        (["simulate", "--step", "10", "--controller", "digital", "--sample-period", "1e-300"],
         ["--sample-period must lie in [1e-05, 1] s"]),
        (["simulate", "--step", "10", "--stop-time", "0", "--output-interval", "-1"],
         ["--stop-time must be > 0 s", "--output-interval must be > 0 s"]),
    ],
)
def test_bad_numbers_are_refused_in_one_line_before_anything_runs(tmp_path, capsys, arguments, fragments):
    code, stderr = _main(capsys, *arguments, "--out", str(tmp_path / "out"))
    assert code == 2, stderr
    for fragment in fragments:
        assert fragment in stderr
    assert len(stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").rglob("*.json"))


#: ``armcosim`` as a terminal starts it: SIGINT handled (this process may have it ignored, and a
#: child inherits an ignored signal).
AS_FROM_A_TERMINAL = ("import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
                      "sys.argv[0] = 'armcosim'; runpy.run_module('cosim', run_name='__main__')")


def test_ctrl_c_stops_a_sweep_without_a_traceback_and_a_rerun_resumes(fmu_paths, tmp_path):
    out = tmp_path / "out"
    # 60 cases of 15 s (some 3 s of native work on one worker): still running when the first are stored
    arguments = ["sweep", "--theta2=0,30,60", "--step1=1:20:1", "--workers", "1", "--out", str(out), "--fmu-dir",
                 str(fmu_paths["PlanarArm"].parent)]
    process = subprocess.Popen([sys.executable, "-c", AS_FROM_A_TERMINAL, *arguments], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True,
                               start_new_session=True)  # its own process group, as a terminal's job
    deadline = time.monotonic() + 120
    while not list(out.glob("cases/*.json")):
        assert time.monotonic() < deadline and process.poll() is None, process.communicate()
        time.sleep(0.1)
    stored = len(list(out.glob("cases/*.json")))
    os.killpg(process.pid, signal.SIGINT)  # Ctrl-C: the whole group, the Dask workers included
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, (f"{stored} cases stored at the interrupt", stderr)
    assert stderr.strip().splitlines()[-1] == "armcosim sweep: interrupted; rerun to resume"
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr
    done = {path: path.stat().st_mtime_ns for path in out.glob("cases/*.json")}
    assert 1 <= len(done) < 60
    result = subprocess.run([sys.executable, "-m", "cosim", *arguments], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert f"({len(done)} stored and reused)" in result.stderr
    assert all(path.stat().st_mtime_ns == stamp for path, stamp in done.items())
    assert len((out / "sweep.csv").read_text().splitlines()) == 61


def test_build_writes_the_native_fmus_for_the_platforms_asked(tmp_path):
    """`armcosim build --platforms linux64`: PlanarArmC, the native controller and ClosedLoopC beside the
    pythonfmu FMUs, each native FMU with the linux64 binary only (and its sources)."""
    result = run("build", "--out", str(tmp_path), "--platforms", "linux64")
    assert result.returncode == 0, result.stderr
    for name in ("PlanarArm", "PlanarArmC", "DigitalPolePlacementControllerC", "ClosedLoop", "ClosedLoopC"):
        assert (tmp_path / f"{name}.fmu").is_file(), name
    for name in ("PlanarArmC", "DigitalPolePlacementControllerC"):
        with zipfile.ZipFile(tmp_path / f"{name}.fmu") as archive:
            binaries = [n for n in archive.namelist() if n.startswith("binaries/")]
        assert binaries == [f"binaries/linux64/{name}.so"], binaries


def test_build_refuses_an_unknown_platform(tmp_path):
    result = run("build", "--out", str(tmp_path), "--platforms", "linux64,win32")
    assert result.returncode == 2
    assert "--platforms: platforms must be some of linux64, win64, darwin64; got 'win32'" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("arguments, fragment", [(["--workers", "0"], "--workers must be a whole number >= 1"),
                                                 (["--stop-time", "-1"], "--stop-time must be > 0 s")])
def test_conclusions_refuses_bad_flags_before_any_work(tmp_path, arguments, fragment):
    result = run("conclusions", "--out", str(tmp_path / "out"), *arguments)
    assert result.returncode == 2 and fragment in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


def test_conclusions_is_a_command():
    result = run("conclusions", "--help")
    assert result.returncode == 0
    assert all(flag in result.stdout for flag in ("--out", "--quick", "--workers", "--scheduler", "--stop-time"))
