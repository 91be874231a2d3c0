"""fmi2Reset, FMU state get/set/serialise (all hidden state), several instances per process."""
import copy
import gc
import json
import math
import sys

import pytest
from fmpy.fmi2 import fmi2Error, fmi2Fatal

from .fmpy_harness import FMICallException

PLANT_OUT = ["theta1", "theta2", "omega1", "omega2", "tau1", "tau2", "x_tip", "y_tip"]

CASES = {
    "PlanarArm": (dict(theta1_0=0.1, theta2_0=0.4, input_extrapolation_order=2), PLANT_OUT,
                  lambda t: dict(u1=0.05 * math.sin(7 * t), u2=0.03 * math.cos(4 * t))),
    "PlanarArmLinear": (dict(theta1_0=-0.2, theta2_0=0.9, input_extrapolation_order=2), PLANT_OUT,
                        lambda t: dict(u1=0.05 * math.sin(7 * t), u2=0.03 * math.cos(4 * t))),
    "PolePlacementController": (
        dict(theta2_eq=0.3, input_extrapolation_order=2, u_path_extrapolation_order=1),
        ["u1", "u2"],
        lambda t: dict(v1=0.1, v2=0.3, y1=0.01 * math.sin(9 * t), y2=0.3 + 0.01 * t),
    ),
}


def _run(instance, inputs, outputs, t0, n, h, read_first=False):
    """n steps from t0; returns the outputs after every step (as floats, compared bit for bit)."""
    record = []
    for k in range(n):
        t = t0 + k * h
        if read_first:  # Jacobi order: read, then set (exercises the controller's read tracking)
            record.append(tuple(instance.get_reals(outputs)))
        instance.set(**inputs(t))
        instance.step(t, h)
        record.append(tuple(instance.get_reals(outputs)))
    return record


@pytest.mark.parametrize("name", list(CASES))
def test_reset_replays_bit_identically(new_instance, name):
    params, outputs, inputs = CASES[name]
    instance = new_instance(name).initialize(**params)
    first = _run(instance, inputs, outputs, 0.0, 40, 5e-4, read_first=True)
    instance.fmu.reset()
    instance.initialize(**params)
    second = _run(instance, inputs, outputs, 0.0, 40, 5e-4, read_first=True)
    assert first == second


@pytest.mark.parametrize("name", list(CASES))
def test_fmu_state_replay_is_bit_identical(new_instance, name):
    params, outputs, inputs = CASES[name]
    h = 5e-4
    instance = new_instance(name).initialize(**params)
    _run(instance, inputs, outputs, 0.0, 25, h, read_first=True)
    instance.get_reals(outputs)  # a read at t: part of the state for the controller
    state = instance.fmu.getFMUstate()
    first = _run(instance, inputs, outputs, 25 * h, 30, h, read_first=True)
    instance.fmu.setFMUstate(state)
    second = _run(instance, inputs, outputs, 25 * h, 30, h, read_first=True)
    assert first == second
    # serialised, and restored into another instance initialised with different parameters
    serialized = instance.fmu.serializeFMUstate(state)
    other = new_instance(name).initialize()
    restored = other.fmu.deSerializeFMUstate(serialized)
    other.fmu.setFMUstate(restored)
    third = _run(other, inputs, outputs, 25 * h, 30, h, read_first=True)
    assert third == first
    instance.fmu.freeFMUstate(state)
    other.fmu.freeFMUstate(restored)


def test_state_includes_the_input_history(new_instance):
    """With extrapolation the step depends on past inputs, which are not FMI variables."""
    params, outputs, inputs = CASES["PlanarArmLinear"]
    a = new_instance("PlanarArmLinear").initialize(**params)
    a.set(u1=0.3)
    a.step(0.0, 1e-3)
    state = a.fmu.getFMUstate()
    a.set(u1=0.0)
    a.step(1e-3, 1e-3)
    expected = a.get("theta1")
    a.set(u1=-0.7)  # disturb history and state
    a.step(2e-3, 1e-3)
    a.fmu.setFMUstate(state)
    a.set(u1=0.0)
    a.step(1e-3, 1e-3)
    assert a.get("theta1") == expected
    a.fmu.freeFMUstate(state)


@pytest.mark.parametrize("name", ["PlanarArm", "PolePlacementController"])
def test_two_instances_in_one_process(new_instance, name):
    params, outputs, inputs = CASES[name]
    other_params = dict(params)
    if name == "PlanarArm":
        other_params.update(theta1_0=1.0, m2=2.0)
    else:
        other_params.update(theta2_eq=1.0, p3_re=-400.0)
    alone_a = _run(new_instance(name).initialize(**params), inputs, outputs, 0.0, 30, 1e-3)
    alone_b = _run(new_instance(name).initialize(**other_params), inputs, outputs, 0.0, 30, 1e-3)
    a = new_instance(name).initialize(**params)
    b = new_instance(name).initialize(**other_params)
    together_a, together_b = [], []
    for k in range(30):
        together_a += _run(a, lambda t: inputs(t + 0.0), outputs, k * 1e-3, 1, 1e-3)
        together_b += _run(b, inputs, outputs, k * 1e-3, 1, 1e-3)
    assert together_a == alone_a
    assert together_b == alone_b
    assert alone_a != alone_b


def test_plant_and_controller_fmus_side_by_side(new_instance):
    """Different FMUs in one process (each with its own copy of pythonfmu's library)."""
    arm = new_instance("PlanarArm").initialize()
    c = new_instance("PolePlacementController").initialize(v1=0.1)
    h = 2.5e-4
    for k in range(20):
        u1, u2 = c.get_reals(["u1", "u2"])
        y1, y2 = arm.get_reals(["theta1", "theta2"])
        arm.set(u1=u1, u2=u2)
        c.set(y1=y1, y2=y2)
        arm.step(k * h, h)
        c.step(k * h, h)
    assert arm.get("theta1") > 0.0


def test_jittered_step_sizes_replay_bit_identically_from_a_cold_cache(new_instance):
    """Masters compute h as a difference of communication points, so it jitters in its last bits;
    the step maps are computed for the canonical h, so a restored state replays bit-identically in an
    instance whose cache is empty, and the cache does not grow with the jitter."""
    params, outputs, inputs = CASES["PolePlacementController"]
    h = 1e-4
    points = [k * h for k in range(81)]
    a = new_instance("PolePlacementController").initialize(**params)

    def run(instance, first, last):
        record = []
        for k in range(first, last):
            t, step = points[k], points[k + 1] - points[k]
            instance.set(**inputs(t))
            instance.step(t, step)
            record.append(tuple(instance.get_reals(outputs)))
        return record

    run(a, 0, 40)
    serialized = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    first = run(a, 40, 80)
    assert len({points[k + 1] - points[k] for k in range(80)}) > 1  # the jitter is real
    cold = new_instance("PolePlacementController").initialize(**params)
    cold.fmu.setFMUstate(cold.fmu.deSerializeFMUstate(serialized))
    assert run(cold, 40, 80) == first


SLAVE_MODULES = {"PlanarArm": "planar_arm", "PlanarArmLinear": "planar_arm_linear",
                 "PolePlacementController": "pole_placement_controller",
                 "DigitalPolePlacementController": "digital_pole_placement_controller"}


@pytest.mark.parametrize("name", list(SLAVE_MODULES))
def test_instantiation_builds_no_new_class_and_no_new_tables(new_instance, extracted, name):
    """pythonfmu 0.7.0 runs the slave script again on every fmi2Instantiate and keeps every class that
    run defines: the slave class must come out the same object, with the same class-level tables, and
    the module's globals keep their reference count (pythonfmu releases them once per run)."""
    new_instance(name).initialize()  # the script is imported by now
    module = sys.modules[SLAVE_MODULES[name]]
    cls = getattr(module, name)
    tables = (cls._specs, cls._vr, cls._kind_by_type, cls._start_values, cls._readable)
    gc.collect()
    classes = sum(1 for obj in gc.get_objects() if isinstance(obj, type) and obj.__name__ == name)
    references = sys.getrefcount(vars(module))
    for _ in range(4):
        instance = extracted[name].instance()
        instance.initialize()
        instance.step(0.0, 1e-3)
        instance.free()
    gc.collect()
    references_after = sys.getrefcount(vars(module))
    assert sum(1 for obj in gc.get_objects() if isinstance(obj, type) and obj.__name__ == name) == classes
    assert getattr(module, name) is cls
    assert all(now is before for now, before in zip(
        (cls._specs, cls._vr, cls._kind_by_type, cls._start_values, cls._readable), tables))
    assert references_after == references


def _serialized_state(new_instance, name, steps=7):
    """A running instance's serialised state as a JSON object, and the instance."""
    params, outputs, inputs = CASES.get(name, (dict(theta2_eq=0.2), ["u1", "u2"],
                                                lambda t: dict(v1=0.1, v2=0.3, y1=0.0, y2=0.2)))
    h = 5e-4
    instance = new_instance(name).initialize(**params)
    _run(instance, inputs, outputs, 0.0, steps, h)
    state = instance.fmu.getFMUstate()
    data = json.loads(bytes(instance.fmu.serializeFMUstate(state)))
    instance.fmu.freeFMUstate(state)
    return data, instance


def _restore(new_instance, name, payload):
    """Deserialise ``payload`` (bytes) into a fresh instance and set it: (raised exception or None, instance)."""
    target = new_instance(name).initialize()
    try:
        state = target.fmu.deSerializeFMUstate(payload)
        target.fmu.setFMUstate(state)
    except FMICallException as error:
        return error, target
    return None, target


def _vr_of(name, variable, extracted):
    return extracted[name].variables[variable].valueReference


def _tampered(data, change):
    data = copy.deepcopy(data)
    change(data)
    return json.dumps(data, allow_nan=True).encode()


TAMPERED = {
    "hidden null": ("PlanarArm", lambda d, vr: d.update(hidden=None), "hidden must be the model's state"),
    "theta1_0 NaN": ("PlanarArm", lambda d, vr: d["values"].__setitem__(vr("theta1_0"), math.nan),
                     "(theta1_0) must be a finite number"),
    "negative mass": ("PlanarArmLinear", lambda d, vr: d["values"].__setitem__(vr("m1"), -1.0),
                      "m1 must be a finite number > 0"),
    "order a string": ("PlanarArm", lambda d, vr: d["values"].__setitem__(vr("input_extrapolation_order"), "2"),
                       "(input_extrapolation_order) must be a whole number"),
    "x cut": ("PlanarArm", lambda d, vr: d["hidden"].update(x=d["hidden"]["x"][:5]),
              "hidden.x must be a list of 6 finite numbers"),
    "dx infinite": ("PlanarArmLinear", lambda d, vr: d["hidden"]["dx"].__setitem__(0, math.inf),
                    "hidden.dx must be a list of 6 finite numbers"),
    "history too long": ("PlanarArm", lambda d, vr: d["hidden"]["history"].update(
        times=[3e-3, 2e-3, 1e-3, 0.0], values=[[0.0, 0.0]] * 4), "at most 3 (input_extrapolation_order 2"),
    "history unordered": ("PlanarArmLinear", lambda d, vr: d["hidden"]["history"]["times"].reverse(),
                          "strictly decreasing"),
    "s cut": ("DigitalPolePlacementController", lambda d, vr: d["hidden"].update(s=d["hidden"]["s"][:1]),
              "hidden.s must be a list of"),
    "period off": ("DigitalPolePlacementController", lambda d, vr: d["hidden"].update(period=d["hidden"]["period"] + 3),
                   "hidden.period"),
    "u_read text": ("PolePlacementController", lambda d, vr: d["hidden"].update(u_read=["a", None]),
                    "hidden.u_read must be a pair"),
    "stepped missing": ("PolePlacementController", lambda d, vr: d["hidden"].pop("stepped"), "hidden.missing stepped"),
    "unknown entry": ("PolePlacementController", lambda d, vr: d.update(extra=1), "unknown entries extra"),
    "other model": ("PlanarArm", lambda d, vr: d.update(model="PlanarArmLinear"), "cannot be restored into PlanarArm"),
    "old version": ("PlanarArm", lambda d, vr: d.update(support_version=1), "support version 1"),
    "other build": ("PlanarArm", lambda d, vr: d.update(guid="{00000000-0000-0000-0000-000000000000}"),
                    "another build of PlanarArm"),
    "bad mode": ("PlanarArmLinear", lambda d, vr: d.update(mode="running"), "mode must be one of"),
    "time NaN": ("PlanarArmLinear", lambda d, vr: d.update(time=math.nan), "time must be a finite number"),
    "fresh output": ("PlanarArm", lambda d, vr: d.update(fresh=[vr("theta1")]), "fresh must list value references"),
}


@pytest.mark.parametrize("case", list(TAMPERED))
def test_a_tampered_state_is_refused_with_a_logged_reason(new_instance, extracted, case):
    """Serialised states are JSON: each edit below is refused by fmi2SetFMUstate (pythonfmu: fmi2Fatal,
    the only failure it can return), and the log names what is wrong."""
    name, change, fragment = TAMPERED[case]
    data, _ = _serialized_state(new_instance, name)
    error, target = _restore(new_instance, name, _tampered(data, lambda d: change(d, lambda v: _vr_of(name, v, extracted))))
    assert error is not None and error.status == fmi2Fatal
    errors = "\n".join(text for status, text in target.messages if status == fmi2Error)
    assert "FMU state refused" in errors and fragment in errors, errors


@pytest.mark.parametrize("payload, fragment", [(b'{"format": "armcosim-fmu-state", "va', "cannot deserialise"),
                                               (b"null", "JSON object"), (b"[1, 2]", "JSON object"),
                                               (b"{}", "not an FMU state"), (b"[" * 100000, "cannot deserialise")],
                         ids=["truncated", "null", "list", "empty", "deeply nested"])
def test_a_state_that_is_no_state_is_refused(new_instance, payload, fragment):
    error, target = _restore(new_instance, "PlanarArmLinear", payload)
    assert error is not None and error.status == fmi2Fatal
    assert fragment in "\n".join(text for status, text in target.messages if status == fmi2Error)


def test_outputs_are_recomputed_from_the_restored_state(new_instance, extracted):
    """An output value in a state is never taken from it: a tampered theta1 reads as the model computes it."""
    data, source = _serialized_state(new_instance, "PlanarArm")
    expected = source.get("theta1")
    error, target = _restore(new_instance, "PlanarArm", _tampered(
        data, lambda d: d["values"].__setitem__(_vr_of("PlanarArm", "theta1", extracted), 123.0)))
    assert error is None
    assert target.get("theta1") == expected != 123.0
