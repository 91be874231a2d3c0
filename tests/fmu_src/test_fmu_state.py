"""fmu_src/armcosim_fmu_state.py: what an FMU state must be before a slave restores it (every
problem named), and its serialisation. The FMUs' own refusals are in test_state.py."""
import math
import re

import pytest

from fmu_src import armcosim_fmu_state as fmu_state
from fmu_src import armcosim_model_description as description_writer

VARIABLES = (
    description_writer.real_input("u", "V", "an input"),
    description_writer.integer_parameter("order", 0, "an order", min=0, max=2),
    description_writer.boolean_output("flag", "a flag"),
)
CONTEXT = dict(model="Model", guid="{g}", variables=VARIABLES, input_vrs=frozenset({0}))


def _state(**changes):
    state = {"format": fmu_state.STATE_FORMAT, "support_version": fmu_state.SUPPORT_VERSION, "model": "Model",
             "guid": "{g}", "mode": "step", "start_time": 0.0, "time": 1.0, "stale": False, "lazy_stale": True,
             "values": [0.5, 1, False], "fresh": [0], "hidden": {}}
    state.update(changes)
    return state


def test_a_consistent_state_passes():
    assert fmu_state.state_problems(_state(), **CONTEXT) == []
    assert fmu_state.state_problems(_state(mode="instantiated", hidden=None, fresh=[]), **CONTEXT) == []


@pytest.mark.parametrize("changes, message", [
    ({"guid": "{other}"}, "a state of another build"),
    ({"mode": "running"}, "mode must be one of instantiated, initialization, step, terminated"),
    ({"time": -1.0}, "is before start_time"),
    ({"start_time": math.nan}, "start_time must be a finite number"),
    ({"stale": 1}, "stale must be true or false"),
    ({"values": [0.5, 1.5, False]}, r"values\[1\] \(order\) must be a whole number"),
    ({"values": [0.5, 1]}, "values must be a list of the 3 variables' values"),
    ({"fresh": [1]}, "fresh must list value references of inputs"),
    ({"hidden": None}, "hidden must be the model's state"),
    ({"extra": 1}, "unknown entries extra"),
])
def test_each_problem_is_named(changes, message):
    problems = fmu_state.state_problems(_state(**changes), **CONTEXT)
    assert len(problems) == 1 and re.search(message, problems[0]), problems


def test_another_model_or_version_is_refused_before_anything_else():
    assert "cannot be restored into Model" in fmu_state.state_problems(_state(model="Other", mode="x"), **CONTEXT)[0]
    assert "support version" in fmu_state.state_problems(_state(support_version=1), **CONTEXT)[0]


def test_serialisation_round_trip_and_bytes_that_are_no_state():
    state = _state(hidden={"x": [math.inf]})
    assert fmu_state.state_from_bytes(fmu_state.state_to_bytes(state)) == state
    broken = fmu_state.state_from_bytes(b"\xff not json")
    assert fmu_state.state_problems(broken, **CONTEXT)[0].startswith("not an FMU state of this FMU (cannot deserialise")
    unserialisable = fmu_state.state_from_bytes(fmu_state.state_to_bytes(_state(hidden={"x": object()})))
    assert "cannot serialise" in fmu_state.state_problems(unserialisable, **CONTEXT)[0]


def test_schema_checkers():
    schema = {"x": fmu_state.finite_numbers(2), "e": fmu_state.optional(fmu_state.finite_numbers(1)),
              "b": fmu_state.boolean, "k": fmu_state.whole_number(1)}
    assert fmu_state.schema_problems({"x": [1, 2.0], "e": None, "b": True, "k": 1}, schema) == []
    problems = fmu_state.schema_problems({"x": [1, math.nan], "e": [True], "b": 0, "k": 0, "z": 1}, schema)
    assert problems == ["unknown entries z", "x must be a list of 2 finite numbers; got 2 entries",
                        "e must be a list of 1 finite numbers; got 1 entries (or null)",
                        "b must be true or false; got 0", "k must be a whole number >= 1; got 0"]
    assert fmu_state.schema_problems([], schema) == ["must be a JSON object; got []"]
