"""pythonfmu 0.7.0's exit-time use of its freed Python state (defect 3 of armcosim_pythonfmu_workarounds).

The freed object is touched only at the very end of the process, and whether that corrupts the heap
depends on its layout: without help the host aborts now and then ("corrupted double-linked list").
tests/fmu_src/c/guard_deleted.c, preloaded, gives every object the export library allocates pages
of its own and makes them inaccessible when it is deleted, so that any later use crashes at once:
the outcome no longer depends on chance.
"""
import signal
import subprocess
import sys
import textwrap

import pytest


PYTHONFMU_FMUS = ["PlanarArm", "PlanarArmLinear", "PolePlacementController", "DigitalPolePlacementController"]

# fmpy simulate, then (optionally) the workaround undone just before the interpreter exits
SIMULATE = textwrap.dedent("""
    import sys
    import fmpy
    result = fmpy.simulate_fmu(sys.argv[1], stop_time=0.01)  # its default step
    print("simulated to", result["time"][-1])
    if sys.argv[2] == "undo":
        sys.modules["armcosim_pythonfmu_workarounds"].RELEASED_AT_EXIT.clear()
""")


def run_guarded(guard_library, fmu, model, mode):
    env = {"LD_PRELOAD": str(guard_library), "WATCH_LIBRARY": f"binaries/linux64/{model}.so",
           "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-c", SIMULATE, str(fmu), mode], capture_output=True, text=True,
                          env=env, timeout=300, check=False)


@pytest.mark.parametrize("model", PYTHONFMU_FMUS)
def test_a_host_exits_cleanly_after_running_a_pythonfmu_fmu(fmu_paths, guard_library, model):
    run = run_guarded(guard_library, fmu_paths[model], model, "keep")
    assert run.returncode == 0, run.stdout + run.stderr
    assert "simulated to 0.01" in run.stdout


def test_without_the_workaround_the_freed_state_is_used_at_exit(fmu_paths, guard_library):
    # the guard finds the defect (and the test above can fail): the same run, the workaround undone
    run = run_guarded(guard_library, fmu_paths["PlanarArm"], "PlanarArm", "undo")
    assert "simulated to 0.01" in run.stdout, run.stderr
    assert run.returncode == -signal.SIGSEGV, run.stdout + run.stderr
