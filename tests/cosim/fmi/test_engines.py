"""cosim.fmi.engines: SSP archives run in Ecos and libcosim, against our Master.

The tiny loop (tests/cosim/fmi/tiny_loop.py): Ecos is strictly Jacobi whatever the connection order
and reproduces the master bit for bit (0.0); libcosim likewise. The real FMUs (theta20 = 30 deg,
10 deg step, 0.25 ms, 0.2 s): Ecos agrees with a container that re-reads ``controller.u`` after the
exchange to rounding and with the master to 1e-12 rad, because PolePlacementController feeds its
K(s)u path with the first u read after a step (the one the plant receives).
"""
import importlib.metadata
import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from cosim.errors import ExportError
from cosim.fmi import engines as engines_module
from cosim.fmi.container import write_container_fmu
from cosim.fmi.engines import run_ssp_in_ecos
from cosim.fmi.master import Master
from cosim.fmi.ssp import write_ssp
from cosim.thesis.experiments import CLOSED_LOOP_INPUT_START, closed_loop_description

from .tiny_loop import (
    EXACT, H, RECORD, STOP, V, X0, max_difference, run_container, run_engine, run_master, tiny_system,
)

try:  # ecospy loads its C++ library (and Debian's libtbb12) at import
    import ecospy  # noqa: F401

    ECOS_ERROR = None
except (ImportError, OSError) as error:  # pragma: no cover - CI installs ecospy
    ECOS_ERROR = f"{type(error).__name__}: {error}"

needs_ecos = pytest.mark.skipif(ECOS_ERROR is not None, reason=f"ecospy cannot be imported ({ECOS_ERROR})")


@needs_ecos
def test_pinned_ecospy_version():
    assert importlib.metadata.version("ecospy") == engines_module.ECOSPY_VERSION == "0.7.2", (
        "cosim.fmi.engines follows ecospy 0.7.2's SSP reader and stepping (see its module docstring); re-measure")

@needs_ecos
def test_ecos_is_strict_jacobi_whatever_the_connection_order(tiny_fmus, tmp_path):
    """Ecos reads every output right after that FMU's doStep, before any input is written."""
    plant_first = run_engine("ecos", tiny_system(tiny_fmus), tmp_path / "a.ssp")
    controller_first = run_engine("ecos", tiny_system(tiny_fmus, "controller_first"), tmp_path / "b.ssp")
    assert len(plant_first) == round(STOP / H) + 1
    assert max_difference(plant_first, controller_first, ("y", "u")) <= EXACT
    assert max_difference(run_master(tiny_system(tiny_fmus)), plant_first) <= EXACT  # measured 0.0
    assert max_difference(run_master(tiny_system(tiny_fmus, "controller_first")), plant_first) <= EXACT


def test_libcosim_is_strict_jacobi_as_the_master(tiny_fmus, tmp_path):
    """libcosim on the tiny loop: the master's values at every step it records (it has no t = 0 row)."""
    pytest.importorskip("libcosimpy")
    result = run_engine("libcosim", tiny_system(tiny_fmus), tmp_path / "l.ssp")
    assert len(result) == round(STOP / H)
    assert max_difference(run_master(tiny_system(tiny_fmus)), result, ("y", "u")) <= EXACT


@needs_ecos
def test_container_and_ecos_agree_on_what_they_record(tiny_fmus, tmp_path):
    system = tiny_system(tiny_fmus)
    ecos = run_engine("ecos", system, tmp_path / "s.ssp", record=["plant.y", "controller.u", "plant.u"])
    container = run_container(system, tmp_path / "c.fmu")
    ecos = ecos.astype([("time", float), ("y", float), ("u_after", float), ("u", float)])
    assert max_difference(ecos, container, ("y", "u", "u_after")) <= EXACT  # measured 0.0


@needs_ecos
def test_all_three_agree_for_a_consistent_start_without_links(tiny_fmus, tmp_path):
    system = tiny_system(tiny_fmus, "controller_first", x0=0.0)
    master = run_master(system)
    container = run_container(system, tmp_path / "c.fmu", input_start_from=None)
    ecos = run_engine("ecos", system, tmp_path / "s.ssp")
    assert max_difference(master, container, ("y", "u")) <= EXACT
    assert max_difference(master, ecos) <= EXACT
    assert np.allclose(ecos["time"], master["time"], rtol=0, atol=1e-12)


@needs_ecos
def test_ecos_applies_the_parameter_set_only_when_asked(tiny_fmus, tmp_path):
    path = write_ssp(tiny_system(tiny_fmus), tmp_path / "s.ssp")
    asked = run_ssp_in_ecos(path, H, 10 * H, RECORD, start_values={"v": V})
    not_asked = run_ssp_in_ecos(path, H, 10 * H, RECORD, parameter_set=None, start_values={"v": V})
    assert asked["y"][0] == X0
    assert not_asked["y"][0] == 0.0  # the FMU's own x0


@needs_ecos
def test_run_ssp_in_ecos_records_at_an_interval_with_the_masters_field_names(tiny_fmus, tmp_path):
    path = write_ssp(tiny_system(tiny_fmus), tmp_path / "s.ssp")
    every_step = run_ssp_in_ecos(path, H, 0.1, ["plant::y", "controller.u", "controller.y"], start_values={"v": V})
    sparse = run_ssp_in_ecos(path, H, 0.1, ["plant::y", "controller.u", "controller.y"], start_values={"v": V},
                             output_interval=10 * H)
    assert sparse.dtype.names == every_step.dtype.names == ("time", "plant_y", "u", "controller_y")
    assert len(sparse) == 11 and sparse["time"][-1] == pytest.approx(0.1)
    assert np.array_equal(sparse["plant_y"], every_step["plant_y"][::10])
    with pytest.raises(ValueError, match="whole multiple"):
        run_ssp_in_ecos(path, H, 0.1, ["plant::y"], output_interval=1.5 * H)
    with pytest.raises(ExportError, match="nope"):
        run_ssp_in_ecos(path, H, 0.1, ["plant::y"], start_values={"plant.nope": 1.0})
    with pytest.raises(ExportError, match="no parameter set 'closed_lop'"):
        run_ssp_in_ecos(path, H, 0.1, ["plant::y"], parameter_set="closed_lop")

# ------------------------------------------------------------------------------ the real FMUs

@needs_ecos
def test_the_arm_loop_in_the_three_engines(fmu_paths, tmp_path):
    """Real FMUs, 10 deg step at theta20 = 30 deg, h = 0.25 ms, 0.2 s (default coupling)."""
    h, stop = 2.5e-4, 0.2
    theta0 = (0.0, math.radians(30.0))
    system = closed_loop_description(fmu_paths["PlanarArm"], fmu_paths["PolePlacementController"], theta0)
    commands = {"v1": theta0[0] + math.radians(10.0), "v2": theta0[1] + math.radians(10.0)}
    names = ("theta1", "theta2", "u1", "u2")
    master = Master(system)
    try:
        by_master = master.simulate(stop, h, h, lambda t: commands,
                                    ["plant.theta1", "plant.theta2", "controller.u1", "controller.u2"])
    finally:
        master.free()

    def container(path, outputs):
        write_container_fmu(system, path, h, outputs, input_start_from=CLOSED_LOOP_INPUT_START)
        return simulate_fmu(str(path), start_values=commands, stop_time=stop, output_interval=h)

    thetas = [("theta1", "plant.theta1"), ("theta2", "plant.theta2")]
    by_container = container(tmp_path / "c.fmu", thetas + [("u1", "plant.u1"), ("u2", "plant.u2")])
    assert max_difference(by_master, by_container, names, h) <= EXACT  # measured 0.0
    write_ssp(system, tmp_path / "s.ssp")
    by_ecos = run_ssp_in_ecos(tmp_path / "s.ssp", h, stop, ["plant.theta1", "plant.theta2", "controller.u1",
                                                            "controller.u2"], start_values=commands)
    rereading = container(tmp_path / "r.fmu", thetas + [("u1", "controller.u1"), ("u2", "controller.u2")])
    assert max_difference(rereading, by_ecos, names, h) <= EXACT
    # The controller feeds its K(s)u path with the first u read at a communication point, so the
    # u Ecos re-reads after setting y does not disturb it: Ecos reproduces our master.
    assert max_difference(by_master, by_ecos, ("theta1", "theta2"), h) <= 1e-12
