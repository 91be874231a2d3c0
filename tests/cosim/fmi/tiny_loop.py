"""A tiny loop of the arm's shape, for the FMI tooling tests: two pythonfmu FMUs and helpers.

* plant: x' = -a x + b u, y = x (u held over a step, integrated exactly; y does not depend on u at
  the same instant, declared in its ModelStructure);
* controller: u = sign (kp (v - y) + ki z), z' = v - y when ``integrate`` (y held over a step); u is
  computed whenever it is read, from the inputs set at that moment (direct feedthrough, like the
  PolePlacementController).
"""
import sys

import numpy as np
from fmpy import simulate_fmu
from pythonfmu import FmuBuilder

from cosim.fmi.container import write_container_fmu
from cosim.fmi.engines import run_ssp
from cosim.fmi.master import Master
from cosim.fmi.ssp import write_ssp
from cosim.fmi.system import Component, Connection, SystemDescription

H = 1e-3
STOP = 1.0
V = 1.0
X0 = 0.5
PLANT = {"a": 1.0, "b": 2.0, "x0": X0}
CONTROLLER = {"kp": 3.0, "ki": 1.5, "sign": 1, "integrate": True}
RECORD = ["plant.y", "controller.u"]
# the container's u: what the plant got (read from its input, so the controller is not read again)
OUTPUTS = [("y", "plant.y"), ("u", "plant.u"), ("u_after", "controller.u")]
LINK = {"controller.y": "plant.x0"}
EXACT = 1e-12

PLANT_SOURCE = '''
import math
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real


class armcosim_export_test_plant(Fmi2Slave):
    """x' = -a x + b u, y = x; u held over a step, integrated exactly."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a = 1.0
        self.b = 1.0
        self.x0 = 0.0
        self.u = 0.0
        self._x = None
        for name in ("a", "b", "x0"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    getter=lambda: self.x0 if self._x is None else self._x))

    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        for unknown in root.iter("Unknown"):
            unknown.set("dependencies", "")  # y does not depend on u at the same instant
        return root

    def exit_initialization_mode(self):
        self._x = self.x0

    def do_step(self, current_time, step_size):
        e = math.exp(-self.a * step_size)
        self._x = e * self._x + (1.0 - e) * self.b / self.a * self.u
        return True
'''

CONTROLLER_SOURCE = '''
from pythonfmu import Boolean, Fmi2Slave, Fmi2Causality, Fmi2Variability, Integer, Real


class armcosim_export_test_controller(Fmi2Slave):
    """u = sign (kp (v - y) + ki z), z' = v - y; u computed when read (direct feedthrough)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.kp = 1.0
        self.ki = 0.0
        self.sign = 1
        self.integrate = True
        self.v = 0.0
        self.y = 0.0
        self.z = 0.0
        for name in ("kp", "ki"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Integer("sign", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Boolean("integrate", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(Real("v", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.input))
        self.register_variable(Real("u", causality=Fmi2Causality.output,
                                    getter=lambda: self.sign * (self.kp * (self.v - self.y) + self.ki * self.z)))

    def exit_initialization_mode(self):
        self.z = 0.0

    def do_step(self, current_time, step_size):
        if self.integrate:
            self.z += step_size * (self.v - self.y)
        return True
'''



def build_tiny_fmus(folder):
    """{"plant": path, "controller": path}: the two tiny FMUs, built into ``folder``."""
    built = {}
    saved_path = list(sys.path)
    try:
        for role, module, source in (
            ("plant", "armcosim_export_test_plant", PLANT_SOURCE),
            ("controller", "armcosim_export_test_controller", CONTROLLER_SOURCE),
        ):
            script = folder / f"{module}.py"
            script.write_text(source)
            built[role] = folder / FmuBuilder.build_FMU(script, dest=folder).name
            sys.modules.pop(module, None)  # FMUs instantiated later import their bundled copy
    finally:
        sys.path[:] = saved_path
    return built


def tiny_system(fmus, order="plant_first", x0=X0):
    connections = [Connection("plant.y", "controller.y"), Connection("controller.u", "plant.u")]
    if order == "controller_first":
        connections.reverse()
    return SystemDescription(
        components=(
            Component("plant", fmus["plant"], dict(PLANT, x0=x0)),
            Component("controller", fmus["controller"], dict(CONTROLLER)),
        ),
        connections=tuple(connections),
        inputs={"v": "controller.v"},
    )


def run_master(system, stop=STOP, step=H):
    master = Master(system)
    try:
        return master.simulate(stop, step, step, lambda t: {"v": V}, RECORD)
    finally:
        master.free()


def run_container(system, path, step=H, stop=STOP, outputs=OUTPUTS, **options):
    options.setdefault("input_start_from", LINK)
    write_container_fmu(system, path, step, outputs, stop_time=stop, **options)
    return simulate_fmu(str(path), start_values={"v": V}, stop_time=stop, output_interval=step)


def on_common_times(a, b, step):
    """Rows of a and b at the same communication points (k = t / step)."""
    index_a = {int(round(t / step)): i for i, t in enumerate(a["time"])}
    rows_b = [i for i, t in enumerate(b["time"]) if int(round(t / step)) in index_a]
    rows_a = [index_a[int(round(b["time"][i] / step))] for i in rows_b]
    assert len(rows_b) >= 0.9 * min(len(a), len(b)), "the runs share too few communication points"
    return a[rows_a], b[rows_b]


def max_difference(a, b, names=("y",), step=H):
    a, b = on_common_times(a, b, step)
    return max(float(np.max(np.abs(a[name] - b[name]))) for name in names)




def run_engine(engine, system, path, step=H, stop=STOP, record=RECORD, **options):
    """The tiny loop as an SSP archive run in ``engine`` ("ecos" or "libcosim")."""
    write_ssp(system, path)
    return run_ssp(path, engine, step, stop, record, start_values={"v": V}, **options)
