"""PolePlacementController: the thesis' compensator (Figure I.2, Eq. IV.2.5) as an FMI 2.0 slave.

    u = G (v - theta_eq) + w,   w = Q^-1(s) [K(s) u + H(s) (y - theta_eq)]

designed at initialisation by ``controller_fmu.manipulator_design`` and realised in state space
(order 4, inputs [u1, u2, y1, y2]). Over a communication step [t, t + h] the state is advanced
exactly (``controller_fmu.discretization``; step maps cached per h, see
``controller_fmu.step_map_cache``) with

* y held at its value at t (``input_extrapolation_order`` = 0) or extrapolated through its values at
  the last 2 or 3 communication points (1, 2);
* the K(s)u path fed by the u this FMU output at t -- the value a master read at t, else the value
  for the current inputs -- held (``u_path_extrapolation_order`` = 0) or extrapolated from its own
  past outputs exactly as a plant with that ``input_extrapolation_order`` extrapolates its u. The
  two must match: the compensator is unstable on its own (a pole in Re(s) > 0 at theta2_eq = 0), so
  the loop is stable only because the K(s)u path sees the u that drives the plant
  (``armcosim reproduce``'s coupling-error table gives the deviation of each scheme).

The output reacts at once to inputs set at the current communication point (direct feedthrough
from v and y); right after a doStep, before any input is set, it is computed with y extrapolated to
t + h (held y for order 0), which is what a master of FMI 2.0's Jacobi scheme reads.
"""
from operator import mul

import numpy as np

import armcosim_controller_common as common
import armcosim_controller_variables as table
import armcosim_fmi_support as fmi
import armcosim_fmu_state as fmu_state
from controller_fmu import manipulator_design
from controller_fmu.discretization import polynomial_hold_discretization
from controller_fmu.input_history import InputHistory
from controller_fmu.reduced_order import fourth_order_design
from controller_fmu.step_map_cache import StepMapCache


class PolePlacementController(fmi.CosimSlave):
    MODEL_DESCRIPTION = (
        "Wolovich pole-placement compensator with state estimation for the planar arm "
        "(Doustmohammadi 1991, Ch. III-IV), integrated exactly per communication step. "
        "COUPLING: the compensator is unstable on its own, so its K(s)u path must see the u that "
        "drives the plant, or the co-simulated loop leaves the continuous one by degrees at ordinary "
        "steps. With PlanarArm or PlanarArmLinear set input_extrapolation_order = 2 in both FMUs and "
        "u_path_extrapolation_order = 2 here (the defaults, every input held, are the plain FMI "
        "coupling, not the thesis' loop). With a plant that holds its inputs set "
        "input_extrapolation_order = 1 and u_path_extrapolation_order = 0 and use steps of 0.1 ms or "
        "less. For plain held-input coupling at ordinary rates use DigitalPolePlacementController."
    )
    VARIABLES = table.pole_placement_controller_variables()
    WATCHED_READS = ("u1", "u2")
    DEFAULT_EXPERIMENT = (0.0, 6.0, 2.5e-4)

    @classmethod
    def prepare_class(cls):
        vr = cls._vr
        cls._vr_v = (vr["v1"], vr["v2"])
        cls._vr_y = (vr["y1"], vr["y2"])
        cls._vr_u = (vr["u1"], vr["u2"])

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._x = [0.0] * 4
        self._u_hist = InputHistory(2, 0)
        self._y_hist = InputHistory(2, 0)
        self._u_read = [None, None]
        self._stepped = False  # whether a doStep has happened since initialisation (see on_read)
        self._y_ext = None
        self._rows = StepMapCache(self._step_rows)
        self.design = None

    # -------------------------------------------------------------- design
    def build(self, p):
        problems = []
        for name in ("input_extrapolation_order", "u_path_extrapolation_order"):
            if p[name] not in (0, 1, 2):
                problems.append(f"{name} must be 0, 1 or 2, got {p[name]!r}")
        if p["design_order"] not in (4, 6):
            problems.append(f"design_order must be 6 or 4, got {p['design_order']!r}")
        poles, observer, params = common.design_arguments(p, problems)
        if problems:
            raise fmi.FmuError(problems)
        if p["design_order"] == 4:  # the real poles p3, p6 at infinity
            design = fourth_order_design(p["theta2_eq"], poles=[poles[k] for k in (0, 1, 3, 4)],
                                         observer_poles=observer, params=params, kv=p["kv"])
        else:
            design = manipulator_design(p["theta2_eq"], poles=poles, observer_poles=observer, params=params,
                                        kv=p["kv"])
        Ac, Bc, Cc, Dc = (np.asarray(m, dtype=float) for m in design.compensator.state_space())
        if Ac.shape != (4, 4) or Bc.shape != (4, 4) or Cc.shape != (2, 4) or Dc.shape != (2, 4):
            raise fmi.FmuError(f"the design's realisation has shapes {Ac.shape}, {Bc.shape}, {Cc.shape}, "
                               f"{Dc.shape}; expected order 4 with inputs [u1, u2, y1, y2]")
        # u = U_x x + U_y (y - eq) + U_v (v - eq): Fig. I.2 solved for u
        out = np.hstack(design.compensator.output_law())
        self._out_rows = tuple(tuple(float(v) for v in row) for row in out)
        self._Ac, self._Bc = Ac, Bc
        self._order = max(p["input_extrapolation_order"], p["u_path_extrapolation_order"])
        self._u_hist = InputHistory(2, p["u_path_extrapolation_order"])
        self._y_hist = InputHistory(2, p["input_extrapolation_order"])
        self._eq = (float(p["theta1_eq"]), float(p["theta2_eq"]))
        self._rows.clear()
        self.design = design
        val, vr = self._val, self._vr
        common.write_gains(val, vr, design.G)
        for k, s in enumerate(design.sigma):
            val[vr[f"sigma{k}"]] = float(s)
        for k, q in enumerate(design.q):
            val[vr[f"q{k}"]] = float(q)

    def _step_rows(self, h, nu, ny):
        """Rows of [Phi | Gamma_u | Gamma_y] for z = [x; c_u; c_y], c_u of length nu, c_y of ny."""
        Phi, Gammas = polynomial_hold_discretization(self._Ac, self._Bc, h, self._order)
        # c_u = [c0(u1), c0(u2), c1(u1), ...] feeds columns 0, 1 of each Gamma_k, c_y columns 2, 3
        return tuple(
            tuple(float(v) for v in Phi[i])
            + tuple(float(Gammas[k // 2][i, k % 2]) for k in range(nu))
            + tuple(float(Gammas[k // 2][i, 2 + k % 2]) for k in range(ny))
            for i in range(4)
        )

    # -------------------------------------------------------------- state and outputs
    def reset_state(self):
        # _u_read is kept: a u read in initialization mode is what the plant starts with
        self._stepped = False
        self._x = [0.0] * 4
        self._u_hist.clear()
        self._y_hist.clear()
        self._y_ext = None

    def compute_outputs(self):
        val = self._val
        eq1, eq2 = self._eq
        vy1, vy2 = self._vr_y
        y_ext, fresh = self._y_ext, self._fresh
        y1 = val[vy1] if (y_ext is None or vy1 in fresh) else y_ext[0]
        y2 = val[vy2] if (y_ext is None or vy2 in fresh) else y_ext[1]
        vv1, vv2 = self._vr_v
        z = self._x + [y1 - eq1, y2 - eq2, val[vv1] - eq1, val[vv2] - eq2]
        r1, r2 = self._out_rows
        vu1, vu2 = self._vr_u
        val[vu1] = sum(map(mul, r1, z))
        val[vu2] = sum(map(mul, r2, z))

    def on_read(self, vrs, values):
        # After a doStep, the FIRST u a master reads is the one it passes to the plant (Jacobi: all
        # gets, then all sets); engines such as Ecos read u once more after setting y, a u the plant
        # never receives, which the K(s)u path must not follow. During initialisation a master may
        # iterate the exchange (Ecos repeats it once per component): there the LAST read counts.
        vu1, vu2 = self._vr_u
        read = self._u_read
        first_only = self._stepped
        for vr, value in zip(vrs, values):
            if vr == vu1 and not (first_only and read[0] is not None):
                read[0] = value
            elif vr == vu2 and not (first_only and read[1] is not None):
                read[1] = value

    def step(self, t, h):
        val = self._val
        r1, r2 = self._u_read
        if self._stale and (r1 is None or r2 is None):
            self.compute_outputs()  # the u for the current inputs, which no master has read yet
            self._stale = False
        vu1, vu2 = self._vr_u
        cu = self._u_hist.push_coefficients(
            t, (val[vu1] if r1 is None else r1, val[vu2] if r2 is None else r2)
        )
        vy1, vy2 = self._vr_y
        cy = self._y_hist.push_coefficients(t, (val[vy1], val[vy2]))
        y_ext = self._y_hist.evaluate(cy, h) if len(cy) > 2 else None
        cy[0] -= self._eq[0]  # the compensator sees y - theta_eq
        cy[1] -= self._eq[1]
        key = (h, len(cu), len(cy))
        rows = self._rows.maps.get(key) or self._rows.get(key)
        z = self._x + cu + cy
        r0, r1, r2, r3 = rows
        self._x = [sum(map(mul, r0, z)), sum(map(mul, r1, z)), sum(map(mul, r2, z)), sum(map(mul, r3, z))]
        self._y_ext = y_ext
        self._u_read = [None, None]
        self._stepped = True

    def hidden_state(self):
        return {
            "x": list(self._x),
            "u_history": self._u_hist.to_json(),
            "y_history": self._y_hist.to_json(),
            "u_read": list(self._u_read),
            "stepped": self._stepped,
            "y_ext": None if self._y_ext is None else list(self._y_ext),
        }

    def hidden_state_problems(self, data):
        def u_read(value):
            if isinstance(value, list) and len(value) == 2 and all(v is None or fmu_state.finite_numbers(1)([v]) is None
                                                                   for v in value):
                return None
            return f"must be a pair, each a finite number or null; got {value!r}"

        return fmu_state.schema_problems(data, {
            "x": fmu_state.finite_numbers(4), "u_history": self._u_hist.problems, "y_history": self._y_hist.problems,
            "u_read": u_read, "stepped": fmu_state.boolean, "y_ext": fmu_state.optional(fmu_state.finite_numbers(2))})

    def restore_hidden_state(self, data):
        self._x = [float(v) for v in data["x"]]
        self._u_hist.restore(data["u_history"])
        self._y_hist.restore(data["y_history"])
        self._u_read = [None if v is None else float(v) for v in data["u_read"]]
        self._stepped = bool(data["stepped"])
        self._y_ext = None if data["y_ext"] is None else [float(v) for v in data["y_ext"]]
