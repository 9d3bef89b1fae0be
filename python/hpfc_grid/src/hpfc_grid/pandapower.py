"""Replace lines of a pandapower net by HPFCs and co-simulate them with a fixed macro step.

    from hpfc_grid.pandapower import GridCoupling
    coupling = GridCoupling(net, macro_step=0.01)
    coupling.add_hpfc(line=0, P_ref=1.722, Q_ref=-0.326)   # pu on 100 MVA, into bus r
    table = coupling.run(5.0, hook=lambda c, t: ...)         # pandas DataFrame

What `add_hpfc` does to the net (the FMU's conventions, MODEL.md sections 1 and 9):

- the line goes out of service; its from-bus becomes the HPFC's sending bus s, its
  to-bus the receiving bus r (`reverse=True` swaps them);
- its series R, X (ohm) become the FMU's `plant.*` and `nominal.*` `R_line`, `X_line` in
  the FMU's per unit: z_base = vn_kv^2 / 100 MVA, times `FMU_Z_FACTOR` = 1.5, because the
  FMU's port power is 1.5 v.i (its current base is 1.5 times the power flow's). The line's
  charging has no counterpart in the FMU: it is dropped (`line_charging="neglect"`) or kept
  as two shunts of B/2 (`"shunts"`);
- the FMU's P_s, Q_s (drawn from bus s) become a load at bus s, its P_r, Q_r (delivered
  into bus r) a static generator at bus r.

The loop (one-step lag; the power flow is algebraic and always uses the newest outputs):

    t = 0:  hook(0); consistent start: injections = schedule, power flow -> V; then, with
            a throw-away FMU instance initialised at V, its outputs -> power flow -> V
            again, until V moves less than 1e-10 pu; the FMUs start at that V
    step k: FMU inputs <- V(t_k) (angles relative to bus s, the FMU's dq reference);
            doStep(t_k, h); injections <- outputs at t_k+1; hook(t_k+1); power flow -> V(t_k+1)

Each HPFC keeps its line's flow at its schedule whatever the rest of the grid does, which
is what makes this explicit scheme stable (examples/ieee30/README.md measures the loop gain).
"""

import math
import time as _time
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .errors import PowerFlowError, UnknownLineError
from .fmu import FMU_Z_FACTOR, OUTPUTS, S_BASE_MVA, HpfcFmu

INIT_TOLERANCE_PU = 1e-10
INIT_ITERATIONS = 10


@dataclass
class Hpfc:
    """One HPFC in the net: where it sits, its schedule and its FMU start values."""

    name: str
    line: int
    bus_s: int
    bus_r: int
    P_ref: float
    Q_ref: float
    Qsh1_ref: float
    r_pu: float  # the line's series R, X in power-flow per unit on 100 MVA
    x_pu: float
    start_values: dict
    load: int = -1  # pandapower indices of the injections
    sgen: int = -1
    shunts: tuple = ()
    outputs: dict = field(default_factory=dict)  # the newest FMU outputs

    @property
    def references(self):
        return self.P_ref, self.Q_ref, self.Qsh1_ref


def line_impedance_pu(net, line):
    """(R, X, B) of a pandapower line in power-flow per unit on 100 MVA and the line's
    voltage level (B: the total charging susceptance)."""
    row = net.line.loc[line]
    vn = float(net.bus.vn_kv[row.from_bus])
    z_base = vn ** 2 / S_BASE_MVA
    r = row.r_ohm_per_km * row.length_km / row.parallel / z_base
    x = row.x_ohm_per_km * row.length_km / row.parallel / z_base
    b = 2 * math.pi * net.f_hz * row.c_nf_per_km * 1e-9 * row.length_km * row.parallel * z_base
    return float(r), float(x), float(b)


def fmu_start_values(r_pu, x_pu, P_ref, Q_ref, Qsh1_ref=0.0, controller=1, observer=False,
                     z_factor=FMU_Z_FACTOR, start_values=None):
    """The FMU start values of an HPFC on a line of power-flow impedance r_pu + j x_pu."""
    R, X = r_pu * z_factor, x_pu * z_factor
    values = {"plant.R_line": R, "nominal.R_line": R, "plant.X_line": X,
              "nominal.X_line": X, "controller": controller, "observer": observer,
              "P_ref": P_ref, "Q_ref": Q_ref, "Qsh1_ref": Qsh1_ref}
    values.update(start_values or {})
    return values


class LocalBank:
    """The HPFCs' FMU instances in this process (the default of `GridCoupling`)."""

    def __init__(self, fmu_path=None):
        self.fmu_path = fmu_path
        self.fmus = []

    def start(self, hpfcs, voltages, steps=None, macro_step=None):
        self.close()
        for hpfc, v in zip(hpfcs, voltages):
            fmu = HpfcFmu(self.fmu_path, hpfc.start_values, name=hpfc.name)
            self.fmus.append(fmu)
            fmu.set_voltages(*v)
            fmu.exit_initialization()
        return [fmu.outputs() for fmu in self.fmus]

    def step(self, t, h, voltages, hpfcs):
        for fmu, hpfc, v in zip(self.fmus, hpfcs, voltages):
            fmu.set_references(*hpfc.references)
            fmu.set_voltages(*v)
            fmu.step(t, h)
        return [fmu.outputs() for fmu in self.fmus]

    def close(self):
        fmus, self.fmus = self.fmus, []
        for fmu in fmus:
            fmu.close()


def probe_outputs(fmu_path, hpfc, voltage):
    """The outputs an HPFC's FMU starts with at bus voltages `voltage` (a throw-away
    instance): what a consistent t = 0 needs before the real instances exist."""
    with HpfcFmu(fmu_path, hpfc.start_values, name=f"{hpfc.name} (probe)") as fmu:
        fmu.set_voltages(*voltage)
        fmu.exit_initialization()
        return fmu.outputs()


def time_grid(duration, macro_step):
    n = round(duration / macro_step)
    if macro_step <= 0 or n < 1 or abs(n * macro_step - duration) > 1e-9 * max(1.0, duration):
        raise ValueError(f"duration {duration} s is not a whole number (>= 1) of macro "
                         f"steps {macro_step} s")
    return n, np.arange(n + 1) * macro_step


class GridCoupling:
    """A pandapower net with HPFCs in place of some of its lines, and the loop that
    co-simulates them (module docstring)."""

    def __init__(self, net, macro_step=0.01, fmu_path=None, z_factor=FMU_Z_FACTOR,
                 line_charging="neglect", bank=None, runpp_options=None):
        if line_charging not in ("neglect", "shunts"):
            raise ValueError(f"line_charging must be 'neglect' or 'shunts', not "
                             f"{line_charging!r}")
        if not macro_step > 0:
            raise ValueError(f"macro step must be > 0 s, not {macro_step}")
        self.net = net
        self.macro_step = float(macro_step)
        self.fmu_path = fmu_path
        self.z_factor = z_factor
        self.line_charging = line_charging
        self.bank = bank if bank is not None else LocalBank(fmu_path)
        self.runpp_options = dict(numba=False, **(runpp_options or {}))
        self.hpfcs = {}
        self.time = 0.0
        self._solved = False
        self._signature = None

    # -- set-up ---------------------------------------------------------------------------
    def add_hpfc(self, line, P_ref, Q_ref, Qsh1_ref=0.0, name=None, controller=1,
                 observer=False, reverse=False, start_values=None):
        """Replace pandapower line `line` by an HPFC that delivers P_ref + j Q_ref (pu on
        100 MVA) into its receiving bus. Returns the `Hpfc`."""
        net = self.net
        if line not in net.line.index:
            raise UnknownLineError(f"the net has no line {line!r} (lines: "
                                   f"{list(net.line.index[:20])}{' ...' if len(net.line) > 20 else ''})")
        if any(h.line == line for h in self.hpfcs.values()):
            raise ValueError(f"line {line} already carries an HPFC")
        row = net.line.loc[line]
        if not row.in_service:
            raise UnknownLineError(f"line {line} is out of service: nothing to replace")
        bus_s, bus_r = int(row.from_bus), int(row.to_bus)
        if reverse:
            bus_s, bus_r = bus_r, bus_s
        vn_s, vn_r = float(net.bus.vn_kv[bus_s]), float(net.bus.vn_kv[bus_r])
        if abs(vn_s - vn_r) > 1e-9 * vn_s:
            raise ValueError(f"line {line} joins buses of {vn_s} kV and {vn_r} kV; an HPFC "
                             "needs both ends at one voltage level")
        name = name or f"hpfc{line}"
        if name in self.hpfcs:
            raise ValueError(f"an HPFC named {name!r} exists already")
        r, x, b = line_impedance_pu(net, line)
        values = fmu_start_values(r, x, P_ref, Q_ref, Qsh1_ref, controller, observer,
                                  self.z_factor, start_values)
        # Let the FMU judge the data now (declared ranges and its own checks), not at t = 0.
        HpfcFmu(self.fmu_path, values, name=name).close()
        hpfc = Hpfc(name, int(line), bus_s, bus_r, float(P_ref), float(Q_ref),
                    float(Qsh1_ref), r, x, values)
        import pandapower as pp

        net.line.loc[line, "in_service"] = False
        hpfc.load = pp.create_load(net, bus_s, p_mw=0.0, q_mvar=0.0, name=f"{name} P_s, Q_s")
        hpfc.sgen = pp.create_sgen(net, bus_r, p_mw=0.0, q_mvar=0.0, name=f"{name} P_r, Q_r")
        if self.line_charging == "shunts":
            b_s = 2 * math.pi * net.f_hz * row.c_nf_per_km * 1e-9 * row.length_km * row.parallel
            hpfc.shunts = tuple(
                pp.create_shunt(net, bus, q_mvar=-0.5 * b_s * vn_s ** 2, p_mw=0.0,
                                name=f"{name} line charging")
                for bus in (bus_s, bus_r))
        self.hpfcs[name] = hpfc
        self._solved = False
        return hpfc

    def set_reference(self, name, P_ref=None, Q_ref=None, Qsh1_ref=None):
        """Change an HPFC's schedule (from a hook: it acts from the next macro step)."""
        hpfc = self.hpfcs[name]
        if P_ref is not None:
            hpfc.P_ref = float(P_ref)
        if Q_ref is not None:
            hpfc.Q_ref = float(Q_ref)
        if Qsh1_ref is not None:
            hpfc.Qsh1_ref = float(Qsh1_ref)

    # -- the grid side ----------------------------------------------------------------------
    def solve(self):
        """One power flow; PowerFlowError if it fails or leaves an HPFC bus unsupplied."""
        import pandapower as pp

        opts = dict(self.runpp_options)
        signature = _structure(self.net)
        if self._solved and signature == self._signature:
            # only PQ injections changed: reuse Ybus and the gen data (the same results,
            # a third of the time)
            opts.update(init="results", check_connectivity=False,
                        recycle=dict(trafo=False, gen=False, bus_pq=True))
        self._signature = signature
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                pp.runpp(self.net, **opts)
        except Exception as exc:
            self._solved = False
            raise PowerFlowError(f"power flow failed at t = {self.time:.6g} s: "
                                 f"{type(exc).__name__}: {exc}") from exc
        res = self.net.res_bus
        for h in self.hpfcs.values():
            for bus in (h.bus_s, h.bus_r):
                if not np.isfinite(res.vm_pu[bus]):
                    raise PowerFlowError(
                        f"bus {bus} of {h.name} has no voltage at t = {self.time:.6g} s: "
                        f"without line {h.line} it is cut off from every slack (an HPFC "
                        "cannot replace a radial line in this injection model)")
        self._solved = True

    def phasors(self, hpfc):
        """(Vs_mag, Vs_angle, Vr_mag, Vr_angle) of the last power flow, angles in rad
        relative to bus s."""
        res = self.net.res_bus
        va_s = res.va_degree[hpfc.bus_s]
        return (float(res.vm_pu[hpfc.bus_s]), 0.0, float(res.vm_pu[hpfc.bus_r]),
                math.radians(res.va_degree[hpfc.bus_r] - va_s))

    def inject(self, hpfc, P_s, Q_s, P_r, Q_r):
        net = self.net
        net.load.loc[hpfc.load, ["p_mw", "q_mvar"]] = (P_s * S_BASE_MVA, Q_s * S_BASE_MVA)
        net.sgen.loc[hpfc.sgen, ["p_mw", "q_mvar"]] = (P_r * S_BASE_MVA, Q_r * S_BASE_MVA)

    def _take(self, outputs):
        for hpfc, out in zip(self.hpfcs.values(), outputs):
            hpfc.outputs = dict(zip(OUTPUTS, out))
            self.inject(hpfc, *out[:4])

    def initial_voltages(self, hook=None):
        """The consistent start (module docstring): the bus phasors at t = 0 for every HPFC."""
        hpfcs = list(self.hpfcs.values())
        self.time = 0.0
        if hook is not None:
            hook(self, 0.0)
        for h in hpfcs:
            self.inject(h, h.P_ref, 0.0, h.P_ref, h.Q_ref)
        self.solve()
        voltages = [self.phasors(h) for h in hpfcs]
        for _ in range(INIT_ITERATIONS):
            self._take([probe_outputs(self.fmu_path, h, v) for h, v in zip(hpfcs, voltages)])
            self.solve()
            new = [self.phasors(h) for h in hpfcs]
            moved = max(abs(a - b) for u, w in zip(new, voltages) for a, b in zip(u, w))
            voltages = new
            if moved < INIT_TOLERANCE_PU:
                break
        return voltages

    def row(self, sample=None):
        """One result row: time, per HPFC its references, bus phasors and FMU outputs, the
        slack's P, Q (pu on 100 MVA) and what `sample(coupling)` returns."""
        out = {"time": self.time}
        for h in self.hpfcs.values():
            vs, _, vr, ang = self.phasors(h)
            out.update({f"{h.name}.P_ref": h.P_ref, f"{h.name}.Q_ref": h.Q_ref,
                        f"{h.name}.Vs_mag": vs, f"{h.name}.Vr_mag": vr,
                        f"{h.name}.Vr_angle": ang})
            out.update({f"{h.name}.{k}": v for k, v in h.outputs.items()})
        ext = self.net.res_ext_grid
        out["slack_p"] = float(ext.p_mw.sum()) / S_BASE_MVA
        out["slack_q"] = float(ext.q_mvar.sum()) / S_BASE_MVA
        if sample is not None:
            out.update(sample(self) or {})
        return out

    # -- the loop ---------------------------------------------------------------------------
    def run(self, duration, hook=None, sample=None, progress=False):
        """Co-simulate `duration` s in macro steps. hook(coupling, t) makes the user's
        changes for time t (loads, sgens, `set_reference`) before that time's power flow;
        sample(coupling) -> dict adds columns to each row; progress: a tqdm bar (True, or a
        file to draw it on). Returns a DataFrame, one row per macro step from t = 0;
        `self.runtime_s` is the wall time."""
        if not self.hpfcs:
            raise ValueError("no HPFC added: call add_hpfc first")
        n, times = time_grid(duration, self.macro_step)
        h = self.macro_step
        hpfcs = list(self.hpfcs.values())
        started = _time.perf_counter()
        try:
            voltages = self.initial_voltages(hook)
            self._take(self.bank.start(hpfcs, voltages, n, h))
            self.solve()
            rows = [self.row(sample)]
            for k in _progress(n, progress, f"HPFC x{len(hpfcs)} + pandapower"):
                voltages = [self.phasors(x) for x in hpfcs]
                self._take(self.bank.step(times[k], h, voltages, hpfcs))
                self.time = times[k + 1]
                if hook is not None:
                    hook(self, self.time)
                self.solve()
                rows.append(self.row(sample))
        finally:
            self.bank.close()
        self.runtime_s = _time.perf_counter() - started
        return pd.DataFrame(rows)


_COUNTED = ("bus", "line", "trafo", "trafo3w", "gen", "ext_grid", "sgen", "load", "shunt",
            "impedance", "ward", "xward", "switch", "storage", "dcline")
_WATCHED = {"gen": ("p_mw", "vm_pu", "in_service"), "ext_grid": ("vm_pu", "va_degree", "in_service"),
            "line": ("in_service",), "trafo": ("in_service", "tap_pos"), "switch": ("closed",),
            "shunt": ("q_mvar", "p_mw", "in_service"), "bus": ("in_service",)}


def _structure(net):
    """What pandapower's recycle would not notice: element counts, generator set-points,
    switching states. A hook that changes any of these gets a full power flow."""
    parts = [tuple(len(net[t]) for t in _COUNTED if t in net)]
    for table, cols in _WATCHED.items():
        if table in net and len(net[table]):
            # column by column as floats: a mixed frame would give an object array, whose
            # bytes are pointers, not values
            parts.extend(net[table][c].to_numpy(dtype=float).tobytes()
                         for c in cols if c in net[table])
    return tuple(parts)


def _progress(n, progress, desc):
    """tqdm over range(n) if progress (True: on stderr; a file object: on that file)."""
    if not progress:
        return range(n)
    from tqdm import tqdm

    out = None if progress is True else progress
    return tqdm(range(n), desc=desc, unit="step", leave=False, file=out)
