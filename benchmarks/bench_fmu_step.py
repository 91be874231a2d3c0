"""Cost of one communication step of each FMU through fmpy, in microseconds.

    python benchmarks/bench_fmu_step.py [--steps 5000] [--repeat 5] [--fmu-dir DIR]

For every configuration it times a loop of steps and reports the best of ``--repeat`` runs:

* ``wrapper``: fmpy's FMU2Slave methods, ``setReal(inputs); doStep; getReal(outputs)``
  (fmpy builds the ctypes arrays on every call);
* ``raw``: the same three FMI calls through the FMU library's C functions (as fmpy typed them) with ctypes arrays built once
  (fmpy/examples/efficient_loops.py's advice), status checked by hand;
* ``doStep``: the raw doStep alone (the slave's own work plus pythonfmu's C++ <-> Python crossing).

The last rows couple PlanarArm (or PlanarArmLinear) and PolePlacementController in FMI 2.0's
Jacobi order (get all outputs, set all inputs, step both), the loop a master runs.
Without ``--fmu-dir`` the FMUs are built into a temporary folder first (cosim.fmi.build).
"""

from __future__ import annotations

import argparse
import ctypes
import shutil
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

PLANT_IN, PLANT_OUT = ["u1", "u2"], ["theta1", "theta2"]
CTRL_IN, CTRL_OUT = ["v1", "v2", "y1", "y2"], ["u1", "u2"]


class Fmu:
    def __init__(self, path, name):
        self.dir = extract(str(path))
        md = read_model_description(self.dir)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.dir, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()

    def init(self, **values):
        fmu = self.fmu
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for name, value in values.items():
            if self.types[name] == "Integer":
                fmu.setInteger([self.vr[name]], [int(value)])
            else:
                fmu.setReal([self.vr[name]], [float(value)])
        fmu.exitInitializationMode()

    def raw(self, inputs, outputs):
        """Prebuilt ctypes arrays and the C functions of the FMU's library (typed by fmpy)."""
        library = self.fmu.dll
        comp = self.fmu.component
        vin = (ctypes.c_uint * len(inputs))(*[self.vr[n] for n in inputs])
        vout = (ctypes.c_uint * len(outputs))(*[self.vr[n] for n in outputs])
        return library.fmi2SetReal, library.fmi2DoStep, library.fmi2GetReal, comp, vin, vout

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def _best(run, repeat):
    return min(run() for _ in range(repeat))


def bench_single(fmu, inputs, outputs, values, h, steps, repeat):
    f = fmu.fmu
    vin = [fmu.vr[n] for n in inputs]
    vout = [fmu.vr[n] for n in outputs]
    state = {"t": 0.0}

    def wrapper():
        t = state["t"]
        t0 = time.perf_counter()
        for _ in range(steps):
            f.setReal(vin, values)
            f.doStep(t, h)
            f.getReal(vout)
            t += h
        state["t"] = t
        return (time.perf_counter() - t0) / steps * 1e6

    set_real, do_step, get_real, comp, cin, cout = fmu.raw(inputs, outputs)
    cvals = (ctypes.c_double * len(values))(*values)
    cres = (ctypes.c_double * len(outputs))()
    nin, nout = len(inputs), len(outputs)

    def raw():
        t = state["t"]
        t0 = time.perf_counter()
        for _ in range(steps):
            if set_real(comp, cin, nin, cvals) or do_step(comp, t, h, 1) or get_real(comp, cout, nout, cres):
                raise RuntimeError("FMI call failed")
            t += h
        state["t"] = t
        return (time.perf_counter() - t0) / steps * 1e6

    def step_only():
        t = state["t"]
        t0 = time.perf_counter()
        for _ in range(steps):
            if do_step(comp, t, h, 1):
                raise RuntimeError("fmi2DoStep failed")
            t += h
        state["t"] = t
        return (time.perf_counter() - t0) / steps * 1e6

    return _best(wrapper, repeat), _best(raw, repeat), _best(step_only, repeat)


def bench_coupled(plant, ctrl, h, steps, repeat):
    fp, fc = plant.fmu, ctrl.fmu
    p_in, p_out = [plant.vr[n] for n in PLANT_IN], [plant.vr[n] for n in PLANT_OUT]
    c_y, c_u = [ctrl.vr[n] for n in ("y1", "y2")], [ctrl.vr[n] for n in CTRL_OUT]
    state = {"t": 0.0}

    def wrapper():
        t = state["t"]
        t0 = time.perf_counter()
        for _ in range(steps):
            u = fc.getReal(c_u)
            y = fp.getReal(p_out)
            fp.setReal(p_in, u)
            fc.setReal(c_y, y)
            fp.doStep(t, h)
            fc.doStep(t, h)
            t += h
        state["t"] = t
        return (time.perf_counter() - t0) / steps * 1e6

    ps, pd, pg, pc, pin, pout = plant.raw(PLANT_IN, PLANT_OUT)
    cs, cd, cg, cc, cy, cu = ctrl.raw(["y1", "y2"], CTRL_OUT)
    u = (ctypes.c_double * 2)()
    y = (ctypes.c_double * 2)()

    def raw():
        t = state["t"]
        t0 = time.perf_counter()
        for _ in range(steps):
            if (cg(cc, cu, 2, u) or pg(pc, pout, 2, y) or ps(pc, pin, 2, u) or cs(cc, cy, 2, y)
                    or pd(pc, t, h, 1) or cd(cc, t, h, 1)):
                raise RuntimeError("FMI call failed")
            t += h
        state["t"] = t
        return (time.perf_counter() - t0) / steps * 1e6

    return _best(wrapper, repeat), _best(raw, repeat)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--fmu-dir", type=Path, default=None, help="folder with the three built FMUs")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="bench_fmus_") as tmp:
        if args.fmu_dir is None:
            from cosim.fmi.build import build_fmus

            paths = build_fmus(tmp)
        else:
            paths = {n: args.fmu_dir / f"{n}.fmu" for n in ("PlanarArm", "PlanarArmLinear", "PolePlacementController")}

        rows = []
        configs = [
            ("PlanarArm", "h=0.25 ms, held u", dict(), 2.5e-4),
            ("PlanarArm", "h=0.25 ms, quadratic u", dict(input_extrapolation_order=2), 2.5e-4),
            ("PlanarArm", "h=1 ms, held u (2 RK4 substeps)", dict(), 1e-3),
            ("PlanarArmLinear", "h=0.25 ms, held u", dict(), 2.5e-4),
            ("PlanarArmLinear", "h=0.25 ms, quadratic u", dict(input_extrapolation_order=2), 2.5e-4),
            ("PolePlacementController", "h=0.25 ms, held", dict(), 2.5e-4),
            ("PolePlacementController", "h=0.25 ms, quadratic y, quadratic u-path",
             dict(input_extrapolation_order=2, u_path_extrapolation_order=2), 2.5e-4),
        ]
        for name, label, params, h in configs:
            fmu = Fmu(paths[name], f"bench_{name}")
            fmu.init(**params)
            if name == "PolePlacementController":
                ins, outs, vals = CTRL_IN, CTRL_OUT, [0.1, 0.0, 0.0, 0.0]
            else:
                ins, outs, vals = PLANT_IN, PLANT_OUT, [1e-3, -1e-3]
            rows.append((name, label) + bench_single(fmu, ins, outs, vals, h, args.steps, args.repeat))
            fmu.close()
        coupled = []
        for plant_name, order in (("PlanarArm", 1), ("PlanarArm", 2), ("PlanarArmLinear", 1)):
            plant = Fmu(paths[plant_name], "bench_plant")
            ctrl = Fmu(paths["PolePlacementController"], "bench_ctrl")
            plant.init(input_extrapolation_order=order)
            ctrl.init(v1=0.01, input_extrapolation_order=order, u_path_extrapolation_order=order)
            coupled.append((f"{plant_name} + PolePlacementController", f"Jacobi, h=0.25 ms, order {order}")
                           + bench_coupled(plant, ctrl, 2.5e-4, args.steps, args.repeat))
            plant.close()
            ctrl.close()

    print(f"us per communication step (best of {args.repeat} x {args.steps} steps)\n")
    header = f"{'FMU':<42} {'configuration':<44} {'wrapper':>8} {'raw':>8} {'doStep':>8}"
    print(header)
    print("-" * len(header))
    for name, label, wrapper, raw, step in rows:
        print(f"{name:<42} {label:<44} {wrapper:8.1f} {raw:8.1f} {step:8.1f}")
    for name, label, wrapper, raw in coupled:
        print(f"{name:<42} {label:<44} {wrapper:8.1f} {raw:8.1f} {'':>8}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
