"""IEEE 30-bus grid (pandapower) co-simulated with the hpfc FMU: paper section 4.4.

The HPFC replaces branch 1-2 of `pandapower.networks.case_ieee30()`. The line is taken out
of service; the FMU gets that branch's R and X (plant and nominal alike, line charging
neglected), its P_s, Q_s become a load at bus 1 and its P_r, Q_r a static generator at
bus 2. A wind farm (static generator, bus 4) follows wind_profile.csv. The master is a
fixed-step loop (see README.md for the scheme, its one-step delay and its stability):

    V(t_k) -> FMU inputs -> doStep(t_k, h) -> P_s, Q_s, P_r, Q_r at t_k+1
           -> injections + wind(t_k+1) -> power flow -> V(t_k+1)

`run_with_hpfc` and `run_without_hpfc` (the original branch back in the network, same
wind) return a `Run` whose table has the same grid columns, in pu on 100 MVA; `summary`
reduces a pair of runs to the figures that run.py prints and the tests check. Bus numbers
in names are the paper's (1-based); pandapower indices are 0-based.
"""

import math
import shutil
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
FMU_PATH = REPO / "target" / "fmu" / "hpfc.fmu"
WIND_CSV = HERE / "wind_profile.csv"

S_BASE_MVA = 100.0  # the FMU's and case_ieee30's base
BUS_S, BUS_R = 0, 1  # HPFC sending bus 1 and receiving bus 2 (pandapower indices)
HPFC_LINE = 0  # pandapower line index of branch 1-2
WIND_BUS = 3  # bus 4: a load bus next to bus 2 (lines 2-4, 3-4, 4-6, trafo 4-12)
WIND_Q_MVAR = -0.01  # the wind farm absorbs 0.01 Mvar (paper section 4.4)
# Neighbouring branches whose flows are plotted (name -> pandapower line index, from-end).
NEIGHBOURS = {"1-3": 1, "2-4": 2}
# The FMU's port power is P = 1.5 v.i (MODEL.md section 1), so its current base is 1.5
# times the power flow's and an impedance in its per unit is 1.5 times the power flow's.
PU_CURRENT_BASE_RATIO = 1.5
P_SCHEDULE, Q_SCHEDULE = 1.722, -0.326  # the paper's pre-scheduled flow into bus 2, pu
SETTLE_S = 0.1  # tracking is judged after this time

# Grid columns that both runs write (pu on 100 MVA, angles in degrees):
#   P_12, Q_12  power delivered into bus 2 by the branch 1-2 path (HPFC P_r, Q_r, or -p_to)
#   P_1, Q_1    power that path draws from bus 1 (HPFC P_s, Q_s, or p_from)
#   slack_p, slack_q  ext_grid at bus 1;  p_1_3, p_2_4  neighbour branches at the from-end
#   vm_2, va_2  bus 2 voltage
GRID_COLUMNS = ("P_12", "Q_12", "P_1", "Q_1", "slack_p", "slack_q") + tuple(
    f"p_{name.replace('-', '_')}" for name in NEIGHBOURS
) + ("vm_2", "va_2")
FMU_COLUMNS = ("v_dc", "i_d", "i_q", "i_sh1d", "i_sh1q", "i_sh2d", "i_sh2q")


@dataclass
class WindProfile:
    """Aggregate active power of the wind farm, linear between samples, held after the end."""

    time: np.ndarray
    p_mw: np.ndarray

    @classmethod
    def load(cls, path=WIND_CSV):
        table = pd.read_csv(path)
        return cls(table["time_s"].to_numpy(float), table["p_mw"].to_numpy(float))

    def at(self, t):
        return float(np.interp(t, self.time, self.p_mw))


def branch_pu(net, line=HPFC_LINE):
    """(R, X, B) of a line in pu on its bus base z_base = vn_kv^2 / S_base."""
    row = net.line.loc[line]
    z_base = net.bus.vn_kv[row.from_bus] ** 2 / S_BASE_MVA
    r = row.r_ohm_per_km * row.length_km / row.parallel / z_base
    x = row.x_ohm_per_km * row.length_km / row.parallel / z_base
    b = 2 * math.pi * net.f_hz * row.c_nf_per_km * 1e-9 * row.length_km * row.parallel * z_base
    return r, x, b


class Grid:
    """case_ieee30 with a wind farm; with_hpfc: branch 1-2 replaced by the HPFC's injections."""

    def __init__(self, with_hpfc, wind_bus=WIND_BUS, wind_on=True):
        import pandapower as pp
        import pandapower.networks as pn

        self._pp = pp
        self.net = net = pn.case_ieee30()
        self.with_hpfc = with_hpfc
        self.branch = branch_pu(net)
        self.wind = pp.create_sgen(net, wind_bus, p_mw=0.0, q_mvar=WIND_Q_MVAR,
                                   name="wind farm", in_service=wind_on)
        if with_hpfc:
            net.line.loc[HPFC_LINE, "in_service"] = False
            # P_s, Q_s are drawn from bus 1: a load. P_r, Q_r are delivered into bus 2: a
            # generator (sgen, generator sign convention).
            self.hpfc_s = pp.create_load(net, BUS_S, p_mw=0.0, q_mvar=0.0, name="HPFC P_s, Q_s")
            self.hpfc_r = pp.create_sgen(net, BUS_R, p_mw=0.0, q_mvar=0.0, name="HPFC P_r, Q_r")
        self._solved = False

    def set_wind(self, p_mw):
        self.net.sgen.loc[self.wind, "p_mw"] = p_mw

    def set_hpfc(self, P_s, Q_s, P_r, Q_r):
        net = self.net
        net.load.loc[self.hpfc_s, ["p_mw", "q_mvar"]] = (P_s * S_BASE_MVA, Q_s * S_BASE_MVA)
        net.sgen.loc[self.hpfc_r, ["p_mw", "q_mvar"]] = (P_r * S_BASE_MVA, Q_r * S_BASE_MVA)

    def solve(self):
        # After the first full run only the PQ injections change: pandapower's recycle
        # reuses Ybus and the gen data (the same results, a third of the time).
        kwargs = dict(numba=False, init="results", check_connectivity=False)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if self._solved:
                self._pp.runpp(self.net, recycle=dict(trafo=False, gen=False, bus_pq=True),
                               **kwargs)
            else:
                self._pp.runpp(self.net, **kwargs)
        self._solved = True

    def phasor(self, bus):
        """(|V| pu, angle rad relative to bus 1, the dq frame's reference)."""
        res = self.net.res_bus
        return float(res.vm_pu[bus]), math.radians(res.va_degree[bus] - res.va_degree[BUS_S])

    def sample(self):
        """The GRID_COLUMNS of the last power flow (P_12 .. Q_1 of the HPFC come from the FMU)."""
        net = self.net
        row = {}
        if not self.with_hpfc:
            line = net.res_line.loc[HPFC_LINE]
            row.update(P_12=-line.p_to_mw, Q_12=-line.q_to_mvar,
                       P_1=line.p_from_mw, Q_1=line.q_from_mvar)
            row = {k: v / S_BASE_MVA for k, v in row.items()}
        row["slack_p"] = net.res_ext_grid.p_mw.iloc[0] / S_BASE_MVA
        row["slack_q"] = net.res_ext_grid.q_mvar.iloc[0] / S_BASE_MVA
        for name, idx in NEIGHBOURS.items():
            row[f"p_{name.replace('-', '_')}"] = net.res_line.p_from_mw[idx] / S_BASE_MVA
        vm, va = self.phasor(BUS_R)
        row.update(vm_2=vm, va_2=math.degrees(va))
        return row


class HpfcFmu:
    """The hpfc FMU through fmpy's low-level FMU2Slave API."""

    def __init__(self, fmu_path=FMU_PATH, start_values=None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = md = read_model_description(str(fmu_path))
        self.vars = {v.name: v for v in md.modelVariables}
        self._dir = extract(str(fmu_path))
        self._failed = False
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=self._dir,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName="hpfc")
        self.slave.instantiate()
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.set(start_values or {})
        self._inputs = [self.vars[n].valueReference
                        for n in ("Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle")]
        self._outputs = ("P_r", "Q_r", "P_s", "Q_s") + FMU_COLUMNS
        self._output_vrs = [self.vars[n].valueReference for n in self._outputs]

    def set(self, values):
        for name, value in values.items():
            var = self.vars[name]
            vr = [var.valueReference]
            if var.type == "Real":
                self.slave.setReal(vr, [float(value)])
            elif var.type == "Integer":
                self.slave.setInteger(vr, [int(value)])
            elif var.type == "Boolean":
                self.slave.setBoolean(vr, [bool(value)])
            else:
                raise TypeError(f"{name}: {var.type} variables are not supported here")

    def get(self, name):
        return self.slave.getReal([self.vars[name].valueReference])[0]

    def set_voltages(self, vs, vr):
        (vs_mag, vs_ang), (vr_mag, vr_ang) = vs, vr
        self.slave.setReal(self._inputs, [vs_mag, vs_ang, vr_mag, vr_ang])

    def exit_initialization(self):
        self.slave.exitInitializationMode()

    def do_step(self, t, h):
        try:
            self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except Exception:
            self._failed = True  # FMI 2.0: after an error only fmi2FreeInstance is allowed
            raise

    def outputs(self):
        return dict(zip(self._outputs, self.slave.getReal(self._output_vrs)))

    def close(self):
        try:
            if not self._failed:
                self.slave.terminate()
        finally:
            self.slave.freeInstance()
            shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


@dataclass
class Run:
    """One co-simulation: the table (one row per macro step, t = 0 included) and the grid
    in its final state."""

    table: pd.DataFrame
    grid: Grid
    runtime_s: float
    settings: dict = field(default_factory=dict)


def _time_grid(duration, macro_step):
    n = round(duration / macro_step)
    if n < 1 or abs(n * macro_step - duration) > 1e-9 * max(1.0, duration):
        raise ValueError(f"duration {duration} s is not a whole number of macro steps "
                         f"{macro_step} s")
    return n, np.arange(n + 1) * macro_step


def _progress(n, progress, desc):
    from tqdm import tqdm

    return tqdm(range(n), desc=desc, unit="step", disable=not progress, leave=False)


def run_with_hpfc(duration=5.0, macro_step=0.01, wind=None, P_ref=P_SCHEDULE,
                  Q_ref=Q_SCHEDULE, observer=False, controller=1, fmu_path=FMU_PATH,
                  wind_bus=WIND_BUS, line_z_scale=PU_CURRENT_BASE_RATIO, start_values=None, progress=False):
    """The coupled run. wind: a WindProfile, or None for the wind farm out of service.
    line_z_scale multiplies the branch R, X given to the FMU: 1.5 by default, the ratio of
    the FMU's per-unit impedance to the power flow's (see README.md on the current base);
    1 gives the branch's R, X literally."""
    n, times = _time_grid(duration, macro_step)
    grid = Grid(with_hpfc=True, wind_bus=wind_bus, wind_on=wind is not None)
    r, x, _ = grid.branch
    r, x = r * line_z_scale, x * line_z_scale
    values = {"plant.R_line": r, "nominal.R_line": r, "plant.X_line": x,
              "nominal.X_line": x, "controller": controller, "observer": observer,
              "P_ref": P_ref, "Q_ref": Q_ref, "Qsh1_ref": 0.0, **(start_values or {})}
    wind_at = wind.at if wind is not None else (lambda t: 0.0)

    started = time.perf_counter()
    # t = 0: with bus 1 the slack, P_s and Q_s move no bus voltage, and the FMU starts in
    # the steady state of its t = 0 inputs with P_r = P_ref, Q_r = Q_ref exactly. So one
    # power flow with the references as bus-2 injection gives the consistent V(0).
    grid.set_wind(wind_at(0.0))
    grid.set_hpfc(P_ref, 0.0, P_ref, Q_ref)
    grid.solve()
    rows = []
    with HpfcFmu(fmu_path, values) as fmu:
        solver_step = fmu.get("solver_step")
        R_sh = (fmu.get("plant.R_sh1"), fmu.get("plant.R_sh2"))
        if abs(macro_step / solver_step - round(macro_step / solver_step)) > 1e-6:
            raise ValueError(f"macro step {macro_step} s is not a multiple of the FMU's "
                             f"solver_step {solver_step} s")
        fmu.set_voltages(grid.phasor(BUS_S), grid.phasor(BUS_R))
        fmu.exit_initialization()

        def record(t):
            y = fmu.outputs()
            grid.set_hpfc(y["P_s"], y["Q_s"], y["P_r"], y["Q_r"])
            grid.solve()
            row = {"time": t, "wind_p": wind_at(t) / S_BASE_MVA}
            row.update(grid.sample())
            row.update(P_12=y["P_r"], Q_12=y["Q_r"], P_1=y["P_s"], Q_1=y["Q_s"])
            row.update({k: y[k] for k in FMU_COLUMNS})
            rows.append(row)

        record(0.0)
        for k in _progress(n, progress, "IEEE 30-bus + HPFC"):
            # V(t_k) of the last power flow, held over the step (the one-step delay).
            fmu.set_voltages(grid.phasor(BUS_S), grid.phasor(BUS_R))
            fmu.do_step(times[k], macro_step)
            grid.set_wind(wind_at(times[k + 1]))
            record(times[k + 1])
    table = pd.DataFrame(rows, columns=["time", "wind_p", *GRID_COLUMNS, *FMU_COLUMNS])
    settings = dict(duration=duration, macro_step=macro_step, P_ref=P_ref, Q_ref=Q_ref,
                    observer=observer, controller=controller, R_line=r, X_line=x,
                    solver_step=solver_step, plant_R_sh=R_sh)
    return Run(table, grid, time.perf_counter() - started, settings)


def run_without_hpfc(duration=5.0, macro_step=0.01, wind=None, wind_bus=WIND_BUS,
                     progress=False):
    """The original grid (branch 1-2 in service) under the same wind, one power flow per
    macro step."""
    n, times = _time_grid(duration, macro_step)
    grid = Grid(with_hpfc=False, wind_bus=wind_bus, wind_on=wind is not None)
    wind_at = wind.at if wind is not None else (lambda t: 0.0)
    started = time.perf_counter()
    rows = []
    for k in _progress(n + 1, progress, "IEEE 30-bus, no HPFC"):
        grid.set_wind(wind_at(times[k]))
        grid.solve()
        row = {"time": times[k], "wind_p": wind_at(times[k]) / S_BASE_MVA}
        row.update(grid.sample())
        rows.append(row)
    table = pd.DataFrame(rows, columns=["time", "wind_p", *GRID_COLUMNS])
    return Run(table, grid, time.perf_counter() - started,
               dict(duration=duration, macro_step=macro_step))


def plain_branch_flow(wind_bus=WIND_BUS):
    """Flow into bus 2 over the original branch 1-2, wind farm off: (P, Q) pu and the
    solved Grid."""
    grid = Grid(with_hpfc=False, wind_bus=wind_bus, wind_on=False)
    grid.solve()
    row = grid.sample()
    return row["P_12"], row["Q_12"], grid


def consistency(fmu_path=FMU_PATH, duration=0.2, macro_step=0.01, observer=False,
                line_z_scale=PU_CURRENT_BASE_RATIO):
    """Wind off, references = the plain branch's own flow into bus 2: the coupled steady
    state against the plain power flow. Returns the largest bus deviations and the
    sending-end and slack differences (pu)."""
    P, Q, plain = plain_branch_flow()
    run = run_with_hpfc(duration, macro_step, wind=None, P_ref=P, Q_ref=Q,
                        observer=observer, fmu_path=fmu_path, line_z_scale=line_z_scale)
    a, b = run.grid.net.res_bus, plain.net.res_bus
    # bus 2 is a PV bus: its generator absorbs whatever Q the branch path does not deliver
    gen2 = plain.net.gen.index[plain.net.gen.bus == BUS_R]
    d_gen2_q = (run.grid.net.res_gen.q_mvar[gen2].sum()
                - plain.net.res_gen.q_mvar[gen2].sum()) / S_BASE_MVA
    last = run.table.iloc[-1]
    p_line = plain.net.res_line.loc[HPFC_LINE]
    return dict(
        P_ref=P, Q_ref=Q,
        max_dvm_pu=float(np.max(np.abs(a.vm_pu - b.vm_pu))),
        max_dva_deg=float(np.max(np.abs(a.va_degree - b.va_degree))),
        dP_r=float(last.P_12 - P), dQ_r=float(last.Q_12 - Q),
        P_s=float(last.P_1), Q_s=float(last.Q_1),
        p_from=p_line.p_from_mw / S_BASE_MVA, q_from=p_line.q_from_mvar / S_BASE_MVA,
        hpfc_loss=float(last.P_1 - last.P_12), line_loss_plain=p_line.pl_mw / S_BASE_MVA,
        d_slack_p=float(last.slack_p - plain.net.res_ext_grid.p_mw.iloc[0] / S_BASE_MVA),
        d_slack_q=float(last.slack_q - plain.net.res_ext_grid.q_mvar.iloc[0] / S_BASE_MVA),
        d_gen2_q=float(d_gen2_q),
        run=run,
    )


def losses(run):
    """Split of the HPFC's active loss P_s - P_r at the last step (pu): line 1.5 R |i|^2,
    converters 1.5 R_sh |i_sh|^2 (plant values), rest (series capacitor current, DC link)."""
    last = run.table.iloc[-1]
    R_sh1, R_sh2 = run.settings["plant_R_sh"]
    line = 1.5 * run.settings["R_line"] * (last.i_d ** 2 + last.i_q ** 2)
    vsc1 = 1.5 * R_sh1 * (last.i_sh1d ** 2 + last.i_sh1q ** 2)
    vsc2 = 1.5 * R_sh2 * (last.i_sh2d ** 2 + last.i_sh2q ** 2)
    total = last.P_1 - last.P_12
    return dict(total=total, line=line, vsc1=vsc1, vsc2=vsc2, rest=total - line - vsc1 - vsc2)


def summary(hpfc, plain, settle=SETTLE_S):
    """Figures of a pair of runs (pu unless named otherwise)."""
    P_ref, Q_ref = hpfc.settings["P_ref"], hpfc.settings["Q_ref"]
    a, b = hpfc.table, plain.table
    after = a.time >= settle - 1e-12
    p0 = b.P_12.iloc[0]
    return dict(
        P_err_rel=float(np.max(np.abs(a.P_12[after] - P_ref)) / abs(P_ref)),
        Q_err=float(np.max(np.abs(a.Q_12[after] - Q_ref))),
        plain_P_min=float(b.P_12.min()), plain_P_max=float(b.P_12.max()),
        plain_P_move_rel=float((b.P_12.max() - b.P_12.min()) / abs(p0)),
        plain_P_dev_rel=float(np.max(np.abs(b.P_12 - p0)) / abs(p0)),
        wind_min=float(a.wind_p.min()), wind_max=float(a.wind_p.max()),
        slack_range_hpfc=float(a.slack_p.max() - a.slack_p.min()),
        slack_range_plain=float(b.slack_p.max() - b.slack_p.min()),
        loss_mean=float(np.mean(a.P_1 - a.P_12)),
        v_dc_min=float(a.v_dc.min()), v_dc_max=float(a.v_dc.max()),
        runtime_hpfc_s=hpfc.runtime_s, runtime_plain_s=plain.runtime_s,
    )
