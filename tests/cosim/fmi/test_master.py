"""The master's communication schedule: computed once per set of arguments, shared read-only, never
changed by a run or a caller; the runs that share it give the same bits as the first."""
import numpy as np
import pytest

from cosim.fmi.master import Master, Schedule, communication_schedule, communication_steps

from .tiny_loop import RECORD, STOP, H, V, tiny_system


def test_the_schedule_is_computed_once_and_cannot_be_written():
    first = communication_schedule(0.0, 15.0, 5e-4, 1e-5, 2.0, (1.0,))
    again = communication_schedule(0, 15, 5e-4, 1e-5, 2, [1.0])  # the same arguments, other types
    assert isinstance(first, Schedule) and all(a is b for a, b in zip(first, again))
    for array in first:
        assert not array.flags.writeable and array.dtype == np.float64
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 1.0
        for array_or_base in (array, array.base):
            with pytest.raises(ValueError, match="WRITEABLE"):  # over an immutable buffer: for good
                array_or_base.flags.writeable = True


def test_the_schedule_is_the_steps_and_fixed_steps_are_the_grid():
    """The arrays are the list's values to the bit; fixed steps are start + k h exactly."""
    for arguments in [(0.0, 15.0, 5e-4), (0.0, 2.0, 2.5e-4, 1e-5, 2.0, (1.0, 1.5)), (0.25, 1.0, 1e-3, 1e-4)]:
        schedule = communication_schedule(*arguments)
        listed = np.array(communication_steps(*arguments))
        for column, array in enumerate(schedule):
            np.testing.assert_array_equal(array, listed[:, column])
    grid = communication_schedule(0.1, 3.1, 1e-3)
    k = np.arange(3000)
    np.testing.assert_array_equal(grid.times, 0.1 + k * 1e-3)
    np.testing.assert_array_equal(grid.ends, grid.times + 1e-3)
    assert np.all(grid.sizes == 1e-3)


def test_a_list_of_steps_is_the_callers_own():
    steps = communication_steps(0.0, 0.01, 1e-3)
    steps.clear()
    assert len(communication_steps(0.0, 0.01, 1e-3)) == 10


def _run(system, commands):
    master = Master(system)
    try:
        return master.simulate(STOP, H, 5 * H, commands, RECORD)
    finally:
        master.free()


def test_runs_that_share_a_schedule_give_the_bits_of_the_first_whatever_the_commands_do(tiny_fmus):
    """The second run finds the schedule of the first; commands that overwrite the times they are given
    change neither that run nor the shared schedule."""
    system = tiny_system(tiny_fmus)
    schedule = communication_schedule(0.0, STOP, H)
    ends = schedule.ends.copy()

    def vandal(times):
        values = np.full(np.shape(times), V)
        times[:] = -1.0  # its own copy
        return {"v": values}

    first = _run(system, lambda times: {"v": V})
    second = _run(system, vandal)
    for name in first.dtype.names:
        np.testing.assert_array_equal(second[name], first[name], err_msg=name)
    np.testing.assert_array_equal(communication_schedule(0.0, STOP, H).ends, ends)
    assert communication_schedule(0.0, STOP, H).ends is schedule.ends
