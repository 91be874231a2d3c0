"""FmuInstance: instances that share one extraction and one loaded library are independent, whatever the
order they are freed in, and fmpy's functions are those of a library loaded on its own."""
import ctypes
import itertools
import math

import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave

from cosim.fmi.adapter import FmuInstance, _LoadedSlave, model_description
from cosim.fmi.extraction import shared_extractions
from cosim.fmi.identity import file_version

from .tiny_loop import PLANT

STEPS = 40
H = 1e-2


def _started(name, fmu, start_values, directory=None):
    unit = FmuInstance(name, fmu, directory=directory)
    unit.instantiate()
    unit.setup_experiment(0.0, 1.0)
    for variable, value in start_values.items():
        unit.set_start_value(variable, value)
    unit.enter_initialization_mode()
    unit.exit_initialization_mode()
    return unit


def _drive(unit, inputs, values, steps, time=0.0):
    """Hold ``values`` on the accessor ``inputs`` for ``steps`` steps of H."""
    for j, value in enumerate(values):
        inputs.values[j] = value
    unit.set_reals(inputs)
    for k in range(steps):
        unit.do_step(time + k * H, H)
    return time + steps * H


def _exact_tiny_plant(x0, u, steps):
    """x' = -a x + b u with u held: x_n = c + e^n (x0 - c), c = b u / a, e = exp(-a H)."""
    a, b = PLANT["a"], PLANT["b"]
    c = b * u / a
    return c + math.exp(-a * H) ** steps * (x0 - c)


@pytest.mark.parametrize("order", list(itertools.permutations(range(3))))
def test_instances_of_one_library_freed_in_any_order_keep_their_own_state(tiny_fmus, order):
    """Three instances of the tiny plant (one extraction, one loaded library), each with its own x0 and
    u; after each free, the others step on and still follow their own exact solution."""
    fmu = tiny_fmus["plant"]
    units = [_started(f"plant{i}", fmu, dict(PLANT, x0=0.1 * (i + 1))) for i in range(3)]
    assert len({unit._extraction.folder for unit in units}) == 1
    assert len({unit._slave.dll._handle for unit in units}) == 1
    inputs = {i: unit.real_accessor(["u"]) for i, unit in enumerate(units)}
    outputs = {i: unit.real_accessor(["y"]) for i, unit in enumerate(units)}
    alive, steps, time = set(range(3)), 0, 0.0
    for freed in order:
        for i in sorted(alive):
            _drive(units[i], inputs[i], [0.5 * (i + 1)], STEPS, time)
        steps, time = steps + STEPS, time + STEPS * H
        for i in sorted(alive):
            y = units[i].get_reals(outputs[i])[0]
            expected = _exact_tiny_plant(0.1 * (i + 1), 0.5 * (i + 1), steps)
            assert y == pytest.approx(expected, rel=1e-12), f"instance {i} after {steps} steps"
        units[freed].terminate()
        units[freed].free()
        alive.discard(freed)


@pytest.mark.parametrize("order", [(0, 1, 2), (2, 0, 1), (1, 2, 0)])
def test_native_instances_sharing_a_library_give_the_bits_of_one_with_a_library_of_its_own(native_fmu_paths,
                                                                                          tmp_path, order):
    """PlanarArmC: three instances driven with different stepper angles, freed one by one in any order,
    and the others stepped on after each free; each ends with the same bits as an instance that was
    extracted into a folder of its own (its own copy of the library) and driven alike."""
    fmu = native_fmu_paths["PlanarArmC"]
    drives = [(0.02 * (i + 1), -0.01 * (i + 1)) for i in range(3)]
    names = ["theta1", "theta2", "omega1", "omega2", "tau1", "tau2"]
    units = [_started(f"arm{i}", fmu, {}) for i in range(3)]
    handles = {unit._slave.dll._handle for unit in units}
    assert len(handles) == 1
    alive, finals, time = set(range(3)), {}, 0.0
    for freed in order:
        for i in sorted(alive):
            _drive(units[i], units[i].real_accessor(["u1", "u2"]), drives[i], STEPS, time)
        time += STEPS * H
        finals[freed] = np.array(units[freed].get_reals(units[freed].real_accessor(names)))
        units[freed].terminate()
        units[freed].free()
        alive.discard(freed)
    for i, done in enumerate(order):  # instance `done` was freed after (i + 1) rounds
        alone = _started("alone", fmu, {}, directory=tmp_path / f"alone{done}")
        try:
            assert alone._slave.dll._handle not in handles  # a library of its own
            time = 0.0
            for _ in range(i + 1):
                time = _drive(alone, alone.real_accessor(["u1", "u2"]), drives[done], STEPS, time)
            reference = np.array(alone.get_reals(alone.real_accessor(names)))
        finally:
            alone.free()
        np.testing.assert_array_equal(finals[done], reference)
        assert abs(reference[0]) > 1e-4  # it moved: a real response


def test_a_shared_library_has_the_functions_fmpy_configures(tiny_fmus):
    """_LoadedSlave reuses the functions fmpy 0.3.32 configured for the library loaded first; they must
    be the functions, argument types and result types fmpy gives a library loaded on its own (a newer
    fmpy that configures them otherwise fails here, not in a run)."""
    fmu = tiny_fmus["plant"]
    unit = FmuInstance("plant", fmu)
    try:
        assert isinstance(unit._slave, _LoadedSlave)
        description = model_description(fmu)
        plain = FMU2Slave(guid=description.guid, unzipDirectory=str(unit._extraction.folder),
                          modelIdentifier=description.coSimulation.modelIdentifier)
        try:
            shared, own = unit._slave._functions, plain._functions
            assert sorted(shared) == sorted(own) and len(own) > 30
            for name in own:
                assert shared[name].argtypes == own[name].argtypes, name
                assert shared[name].restype == own[name].restype, name
                assert _address(shared[name]) == _address(own[name]), name
        finally:
            plain.freeLibrary()
    finally:
        unit.free()


def _address(function):
    return ctypes.cast(function, ctypes.c_void_p).value


def test_free_twice_and_free_without_instantiate_hand_the_extraction_back_once(tiny_fmus):
    fmu = tiny_fmus["plant"]
    before = shared_extractions().get(file_version(fmu), 0)
    first, second = FmuInstance("first", fmu), FmuInstance("second", fmu)
    first.instantiate()
    assert shared_extractions()[file_version(fmu)] == before + 2
    for unit in (first, second, first, second):
        unit.free()
    assert shared_extractions()[file_version(fmu)] == before
