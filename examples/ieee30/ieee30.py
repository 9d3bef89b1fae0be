"""IEEE 30-bus grid (pandapower) co-simulated with the hpfc FMU: paper section 4.4.

Built on the hpfc_grid package (python/hpfc_grid): its `GridCoupling` replaces branch 1-2
of `pandapower.networks.case_ieee30()` by the HPFC (line out of service, its R and X in the
FMU's per unit with the factor 1.5, line charging neglected, P_s, Q_s a load at bus 1 and
P_r, Q_r a static generator at bus 2) and runs the fixed-step loop; this module adds the
wind farm (static generator, bus 4, following wind_profile.csv) as the loop's hook and the
figures of the study (see README.md for the scheme, its one-step delay and its stability):

    V(t_k) -> FMU inputs -> doStep(t_k, h) -> P_s, Q_s, P_r, Q_r at t_k+1
           -> injections + wind(t_k+1) -> power flow -> V(t_k+1)

`run_with_hpfc` and `run_without_hpfc` (the original branch back in the network, same
wind) return a `Run` whose table has the same grid columns, in pu on 100 MVA; `summary`
reduces a pair of runs to the figures that run.py prints and the tests check. Bus numbers
in names are the paper's (1-based); pandapower indices are 0-based.
"""

import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from hpfc_grid import FMU_Z_FACTOR, HpfcFmu
from hpfc_grid.pandapower import GridCoupling, line_impedance_pu, time_grid

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
FMU_PATH = REPO / "target" / "fmu" / "hpfc.fmu"
WIND_CSV = HERE / "wind_profile.csv"

S_BASE_MVA = 100.0  # the FMU's and case_ieee30's base
BUS_S, BUS_R = 0, 1  # HPFC sending bus 1 and receiving bus 2 (pandapower indices)
HPFC_LINE = 0  # pandapower line index of branch 1-2
HPFC_NAME = "hpfc"  # its name in the coupling's table (columns hpfc.P_r, ...)
WIND_BUS = 3  # bus 4: a load bus next to bus 2 (lines 2-4, 3-4, 4-6, trafo 4-12)
WIND_Q_MVAR = -0.01  # the wind farm absorbs 0.01 Mvar (paper section 4.4)
# Neighbouring branches whose flows are plotted (name -> pandapower line index, from-end).
NEIGHBOURS = {"1-3": 1, "2-4": 2}
# The FMU's port power is P = 1.5 v.i (docs/model.md section 1), so its current base is 1.5
# times the power flow's and an impedance in its per unit is 1.5 times the power flow's.
PU_CURRENT_BASE_RATIO = FMU_Z_FACTOR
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
    return line_impedance_pu(net, line)


class Grid:
    """case_ieee30 with a wind farm; with_hpfc: branch 1-2 is to be replaced by the HPFC
    (by `run_with_hpfc`'s GridCoupling, which owns the HPFC's injections and the solves)."""

    def __init__(self, with_hpfc, wind_bus=WIND_BUS, wind_on=True):
        import pandapower as pp
        import pandapower.networks as pn

        self._pp = pp
        self.net = net = pn.case_ieee30()
        self.with_hpfc = with_hpfc
        self.branch = branch_pu(net)
        self.wind = pp.create_sgen(net, wind_bus, p_mw=0.0, q_mvar=WIND_Q_MVAR,
                                   name="wind farm", in_service=wind_on)
        self._solved = False

    def set_wind(self, p_mw):
        self.net.sgen.loc[self.wind, "p_mw"] = p_mw

    def solve(self):
        """The plain grid's power flow (recycling as GridCoupling.solve does)."""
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


@dataclass
class Run:
    """One co-simulation: the table (one row per macro step, t = 0 included) and the grid
    in its final state."""

    table: pd.DataFrame
    grid: Grid
    runtime_s: float
    settings: dict = field(default_factory=dict)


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
    time_grid(duration, macro_step)  # refuse a bad duration before building anything
    grid = Grid(with_hpfc=True, wind_bus=wind_bus, wind_on=wind is not None)
    wind_at = wind.at if wind is not None else (lambda t: 0.0)
    coupling = GridCoupling(grid.net, macro_step, fmu_path=fmu_path, z_factor=line_z_scale)
    hpfc = coupling.add_hpfc(HPFC_LINE, P_ref, Q_ref, name=HPFC_NAME, controller=controller,
                             observer=observer, start_values=start_values)
    with HpfcFmu(fmu_path, hpfc.start_values) as fmu:
        solver_step = fmu.get("solver_step")
        R_sh = (fmu.get("plant.R_sh1"), fmu.get("plant.R_sh2"))
    if abs(macro_step / solver_step - round(macro_step / solver_step)) > 1e-6:
        raise ValueError(f"macro step {macro_step} s is not a multiple of the FMU's "
                         f"solver_step {solver_step} s")

    def hook(_coupling, t):
        grid.set_wind(wind_at(t))

    def sample(c):
        row = {"wind_p": wind_at(c.time) / S_BASE_MVA}
        row.update(grid.sample())
        return row

    started = time.perf_counter()
    result = coupling.run(duration, hook=hook, sample=sample, progress=progress)
    table = result[["time", "wind_p"]].copy()
    pre = f"{HPFC_NAME}."
    for col in GRID_COLUMNS:
        table[col] = result[col] if col in result else np.nan
    table["P_12"], table["Q_12"] = result[pre + "P_r"], result[pre + "Q_r"]
    table["P_1"], table["Q_1"] = result[pre + "P_s"], result[pre + "Q_s"]
    for col in FMU_COLUMNS:
        table[col] = result[pre + col]
    settings = dict(duration=duration, macro_step=macro_step, P_ref=P_ref, Q_ref=Q_ref,
                    observer=observer, controller=controller,
                    R_line=hpfc.start_values["plant.R_line"],
                    X_line=hpfc.start_values["plant.X_line"],
                    solver_step=solver_step, plant_R_sh=R_sh)
    return Run(table, grid, time.perf_counter() - started, settings)


def run_without_hpfc(duration=5.0, macro_step=0.01, wind=None, wind_bus=WIND_BUS,
                     progress=False):
    """The original grid (branch 1-2 in service) under the same wind, one power flow per
    macro step."""
    n, times = time_grid(duration, macro_step)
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
