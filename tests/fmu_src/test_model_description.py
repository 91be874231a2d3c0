"""The model descriptions: fmpy finds no problem; units, descriptions, structure, capabilities."""
import math
import subprocess
import sys

import pytest
from fmpy.validation import validate_fmu

from fmu_src import armcosim_model_description as description_writer

NAMES = ("PlanarArm", "PlanarArmLinear", "PolePlacementController", "DigitalPolePlacementController")

PLANT_INPUTS = ["u1", "u2"]
PLANT_OUTPUTS = ["theta1", "theta2", "omega1", "omega2", "tau1", "tau2", "dtheta_e1", "dtheta_e2", "x_tip", "y_tip",
                 "slip"]
PLANT_PARAMETERS = ["theta1_0", "theta2_0", "m1", "m2", "I1", "I2", "lc1", "lc2", "l1", "l2", "kf", "kv",
                    "ktau", "tau_max", "input_extrapolation_order"]
# appended after every other variable, so that the older value references stay
PLANT_APPENDED_PARAMETERS = ["payload"]
POLES = [f"p{i}_{part}" for i in range(1, 7) for part in ("re", "im")]


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validate_finds_no_problem(fmu_paths, name):
    assert validate_fmu(str(fmu_paths[name])) == []


def test_fmpy_validate_cli(fmu_paths):
    result = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(fmu_paths["PolePlacementController"])],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "No problems found" in result.stdout


@pytest.mark.parametrize("name", NAMES)
def test_every_variable_is_described_and_angles_display_in_deg(extracted, name):
    md = extracted[name].model_description
    units = {u.name: [d.name for d in u.displayUnits] for u in md.unitDefinitions}
    assert units["rad"] == ["deg"]
    for v in md.modelVariables:
        assert v.description, v.name
        if v.unit == "rad":
            assert v.displayUnit == "deg", v.name
    rad = [u for u in md.unitDefinitions if u.name == "rad"][0]
    assert rad.displayUnits[0].factor == pytest.approx(180.0 / math.pi, rel=1e-15)
    assert md.defaultExperiment.stepSize is not None and md.defaultExperiment.stopTime is not None
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    assert cs.canHandleVariableCommunicationStepSize


@pytest.mark.parametrize("name", ["PlanarArm", "PlanarArmLinear"])
def test_plant_interface_and_no_feedthrough(extracted, name):
    md = extracted[name].model_description
    by_name = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.modelVariables if v.causality == "input"] == PLANT_INPUTS
    assert [v.name for v in md.modelVariables if v.causality == "output"] == PLANT_OUTPUTS
    parameters = [v.name for v in md.modelVariables if v.causality == "parameter"]
    assert parameters[: len(PLANT_PARAMETERS)] == PLANT_PARAMETERS
    if name == "PlanarArm":
        assert parameters[len(PLANT_PARAMETERS):] == ["max_substep", "torque_model", *PLANT_APPENDED_PARAMETERS]
    else:
        assert parameters == PLANT_PARAMETERS + PLANT_APPENDED_PARAMETERS
    assert md.modelVariables[-1].name == "payload"
    payload = by_name["payload"]
    assert (payload.unit, payload.type, float(payload.start)) == ("kg", "Real", 0.0)
    assert "point mass at the tip of link 2" in payload.description
    for unknown in md.outputs:
        assert unknown.dependencies == [], unknown.variable.name  # no direct feedthrough from u
    assert by_name["u1"].unit == "V" and by_name["theta1"].unit == "rad" and by_name["tau1"].unit == "N.m"
    assert by_name["x_tip"].unit == "m" and by_name["omega2"].unit == "rad/s"
    assert by_name["slip"].type == "Boolean"
    assert by_name["input_extrapolation_order"].type == "Integer"
    assert by_name["input_extrapolation_order"].start == "0"
    initial = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.initialUnknowns}
    assert set(initial) == set(PLANT_OUTPUTS)
    assert initial["theta1"] == ["theta1_0"] and initial["omega1"] == []
    assert initial["x_tip"] == sorted(["theta1_0", "theta2_0", "l1", "l2"])


@pytest.mark.parametrize("name", ["PolePlacementController", "DigitalPolePlacementController"])
def test_controllers_do_not_have_the_payload(extracted, name):
    # the controller is designed for the arm of the thesis, without a payload: only the plants have it
    names = {v.name for v in extracted[name].model_description.modelVariables}
    assert "payload" not in names and "m2" in names


def test_controller_interface_and_feedthrough(extracted):
    md = extracted["PolePlacementController"].model_description
    by_name = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.modelVariables if v.causality == "input"] == ["v1", "v2", "y1", "y2"]
    assert [v.name for v in md.modelVariables if v.causality == "output"] == ["u1", "u2"]
    parameters = [v.name for v in md.modelVariables if v.causality == "parameter"]
    for name in ["theta1_eq", "theta2_eq", *POLES, "obs1", "obs2", "obs3", "obs4", "kv",
                 "input_extrapolation_order", "u_path_extrapolation_order"]:
        assert name in parameters, name
    calculated = [v.name for v in md.modelVariables if v.causality == "calculatedParameter"]
    assert calculated[:4] == ["g11", "g12", "g21", "g22"]
    assert calculated[4:40] == [f"sigma{k}" for k in range(36)]
    for unknown in md.outputs:
        # u = G v + ... + D_y y: direct feedthrough from v and y (and none from anything else)
        assert sorted(d.name for d in unknown.dependencies) == ["v1", "v2", "y1", "y2"]
    initial = {u.variable.name for u in md.initialUnknowns}
    assert {"u1", "u2", "g11", "sigma0", "sigma35"} <= initial
    thesis = [-3.2, -0.2, -3.2, 0.2, -900.0, 0.0, -3.0, -1.0, -3.0, 1.0, -800.0, 0.0]
    assert [float(by_name[n].start) for n in POLES] == thesis
    assert [float(by_name[f"obs{i}"].start) for i in range(1, 5)] == [-0.5, -1.0, -1.1, -1.5]
    assert by_name["u_path_extrapolation_order"].start == "0"


def test_var_rejects_incomplete_declarations():
    with pytest.raises(ValueError, match="start value"):
        description_writer.Var("u", "Real", "input", "an input")
    with pytest.raises(ValueError, match="unit"):
        description_writer.Var("u", "Real", "input", "an input", start=0.0, unit="furlong")
    assert description_writer.real_input("a", "rad", "an angle").display_unit == "deg"
