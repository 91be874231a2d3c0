"""A process that ran plain pythonfmu FMUs (no armcosim workaround bundled: the tiny loop) through the
master exits cleanly (cosim.fmi.pythonfmu_exit).

pythonfmu 0.7.0's export library writes into its freed Python state at process exit; unguarded that
corrupts the heap now and then (the suite aborted after all its tests passed, "corrupted double-linked
list"). tests/fmu_src/c/guard_deleted.c, preloaded, makes every object the watched libraries allocate
inaccessible once deleted, so that the late write crashes at once (SIGSEGV) whatever the heap's layout.
"""
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from cosim.fmi.compiled_loop import jacobi_steps_function

ROOT = Path(__file__).resolve().parents[3]

# the tiny loop through the master, Python loop and (if built) the compiled loop, then the exit
RUN = textwrap.dedent("""
    import atexit
    import sys
    from cosim.fmi import pythonfmu_exit
    from cosim.fmi.master import Master
    from cosim.fmi.system import Component, Connection, SystemDescription

    plant, controller, compiled, mode = sys.argv[1:]
    system = SystemDescription(
        components=(Component("plant", plant, {"a": 1.0, "b": 2.0, "x0": 0.5}),
                    Component("controller", controller, {"kp": 3.0, "ki": 1.5, "sign": 1, "integrate": True})),
        connections=(Connection("plant.y", "controller.y"), Connection("controller.u", "plant.u")),
        inputs={"v": "controller.v"})
    for flag in (False, compiled == "1"):
        master = Master(system, compiled_loop=flag)
        try:
            rows = master.simulate(0.05, 1e-3, 1e-3, lambda t: {"v": 1.0}, ["plant.y", "controller.u"])
        finally:
            master.free()
        print("ran", len(rows))
    loaded = [path for path in pythonfmu_exit.loaded_fmu_libraries() if "armcosim_export_test_" in path]
    print("loaded", len(loaded))
    if mode == "undo":  # the fix undone just before the interpreter exits
        atexit.unregister(pythonfmu_exit.release_pythonfmu_states)
    elif mode == "twice":  # released now (the libraries stay loaded), then again at exit: no effect
        print("released", len([path for path in pythonfmu_exit.release_pythonfmu_states() if path in loaded]))
""")


def run_guarded(guard_library, tiny_fmus, mode):
    compiled = "1" if jacobi_steps_function() is not None else "0"  # built (cached) here, not under the guard
    environment = {"LD_PRELOAD": str(guard_library), "WATCH_LIBRARY": "binaries/linux64/armcosim_export_test_",
                   "PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT)}
    # where the compiled loop is cached, so that the subprocess finds it built
    environment.update({key: os.environ[key] for key in ("HOME", "ARMCOSIM_CACHE_DIR", "XDG_CACHE_HOME", "CC")
                        if key in os.environ})
    return subprocess.run([sys.executable, "-c", RUN, str(tiny_fmus["plant"]), str(tiny_fmus["controller"]),
                           compiled, mode], cwd=ROOT, capture_output=True, text=True, env=environment,
                          timeout=120, check=False)


@pytest.mark.parametrize("mode", ["keep", "twice"])
def test_a_master_of_plain_pythonfmu_units_exits_cleanly(guard_library, tiny_fmus, mode):
    run = run_guarded(guard_library, tiny_fmus, mode)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.count("ran 51") == 2 and "loaded 2" in run.stdout  # the libraries stay loaded
    if mode == "twice":
        assert "released 2" in run.stdout


def test_without_the_release_the_freed_state_is_used_at_exit(guard_library, tiny_fmus):
    # the guard finds the defect (and the test above can fail): the same run, the release undone
    run = run_guarded(guard_library, tiny_fmus, "undo")
    assert run.stdout.count("ran 51") == 2, run.stderr
    assert run.returncode == -signal.SIGSEGV, run.stdout + run.stderr
