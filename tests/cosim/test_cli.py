"""`armcosim design` end to end: table layout, JSON keys, one-line errors."""
import json
import subprocess
import sys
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
