"""The two-bus test system of scenario 2 (docs/model.md section 2.2, the paper's Fig. 1): a phasor network.

    E_s --jX_s-- bus s ==== HPFC branch (the FMU) ==== bus r --jX_r-- E_r
                     \\                              /
                      `--- Z/2 --- m --- Z/2 ------'      line 2, fault R_f at its middle m

Two ideal sources E_s, E_r behind reactances X_s, X_r; between bus s and bus r the HPFC
branch (the FMU: it draws S_s = P_s + j Q_s at bus s and delivers S_r = P_r + j Q_r into
bus r) and a plain line 2 of impedance Z in two halves. A three-phase fault is a shunt
resistance R_f from the middle m of line 2 to ground. The network is algebraic (a phasor
model): its admittance matrix, with m eliminated, is 2x2, and the HPFC's injections make
it nonlinear.

Per unit: S_base = 100 MVA like the FMU, voltages in pu of the nominal phase peak (the FMU's
voltage inputs), S = V conj(I) here. The FMU's port power is P = 1.5 (v_d i_d + v_q i_q)
(docs/model.md section 1), so its current base is 1.5 times this network's and an impedance in
the FMU's per unit is 1.5 times the same impedance here (examples/ieee30/README.md). Line 2
is "the same line" as the HPFC's plant line: the FMU's plant.R_line, plant.X_line = 0.055,
0.275 (its pu) divided by 1.5, i.e. 0.0367 + j 0.1833 pu here.

How the HPFC enters a solve (`injection`):

- "power" (constant power): S_s, S_r as given; Newton on the complex bus voltages.
- "current": the currents I = conj(S / V_held) the FMU carried at the voltages it was
  given over the last step; the network is then linear. This is exact for the FMU's last
  step (its S was produced at V_held) and keeps the HPFC's currents continuous when the
  network jumps (a fault), as its inductors do.

All angles are in rad in the frame of the pre-fault v_s (the design puts v_s = 1 /_ 0 before
the fault, as in the paper's scenarios: the FMU's dq frame is aligned with v_s).
"""

import cmath
import math
from dataclasses import dataclass, field

import numpy as np

# The FMU's current base over the network's (its P = 1.5 v.i), see the module docstring.
PU_CURRENT_BASE_RATIO = 1.5
# The FMU's plant line (docs/model.md section 2, Table 1, +10 %), in the FMU's per unit.
HPFC_PLANT_LINE = complex(0.055, 0.275)
LINE_Z = HPFC_PLANT_LINE / PU_CURRENT_BASE_RATIO

NEWTON_TOL = 1e-11  # largest current mismatch at a bus, pu
NEWTON_MAX_ITER = 40


class NetworkDidNotConverge(RuntimeError):
    """The Newton iteration found no network solution (a constant-power injection beyond
    what the network can carry at that operating point, e.g. deep in a fault)."""


@dataclass(frozen=True)
class TwoBusData:
    """The network's data (pu, network base). E_s, E_r: source phasors."""

    E_s: complex
    E_r: complex
    X_s: float
    X_r: float
    Z_line: complex = LINE_Z  # line 2, both halves

    def describe(self):
        return (f"E_s = {abs(self.E_s):.4f} /_ {math.degrees(cmath.phase(self.E_s)):.3f} deg, "
                f"E_r = {abs(self.E_r):.4f} /_ {math.degrees(cmath.phase(self.E_r)):.3f} deg, "
                f"X_s = {self.X_s:g}, X_r = {self.X_r:g}, line 2 Z = {self.Z_line.real:.4f} + "
                f"j {self.Z_line.imag:.4f} pu")


@dataclass(frozen=True)
class Fault:
    """A shunt resistance R_f (pu) at the middle of line 2, applied on [t_on, t_on + duration)."""

    R_f: float
    t_on: float = 0.2
    duration: float = 0.1  # 5 cycles at 50 Hz
    name: str = "fault"

    @property
    def t_off(self):
        return self.t_on + self.duration

    def active(self, t, eps=1e-9):
        """Fault status at a communication point t (a point within eps of a switching time
        counts as after it: the fault is on at t_on and off at t_off)."""
        return self.t_on - eps <= t < self.t_off - eps


@dataclass
class Solution:
    """One network solution: bus voltages (complex pu), the voltage at the fault point,
    the HPFC's injections used (S_s drawn at s, S_r delivered at r) and Newton's
    iterations (0 for a linear solve)."""

    V_s: complex
    V_r: complex
    V_m: complex
    S_s: complex
    S_r: complex
    R_f: float | None
    iterations: int
    data: TwoBusData = field(repr=False)

    def phasors(self):
        """(|v_s|, angle v_s, |v_r|, angle v_r): the FMU's inputs Vs_mag .. Vr_angle."""
        return abs(self.V_s), cmath.phase(self.V_s), abs(self.V_r), cmath.phase(self.V_r)

    # --- the power balance, element by element (a check of the solve)
    def source_powers(self):
        """Complex power delivered by E_s into bus s and by E_r into bus r."""
        d = self.data
        I_s = (d.E_s - self.V_s) / (1j * d.X_s)
        I_r = (d.E_r - self.V_r) / (1j * d.X_r)
        return d.E_s * I_s.conjugate(), d.E_r * I_r.conjugate()

    def line2_currents(self):
        """Currents of line 2's halves: s -> m and m -> r."""
        z = self.data.Z_line / 2
        return (self.V_s - self.V_m) / z, (self.V_m - self.V_r) / z

    def fault_power(self):
        return 0.0 if self.R_f is None else abs(self.V_m) ** 2 / self.R_f

    def balance(self):
        """Active power: sources = line-2 losses + fault + HPFC (P_s - P_r); returns the
        remainder (should be ~0) and the terms."""
        g_s, g_r = self.source_powers()
        i1, i2 = self.line2_currents()
        line = self.data.Z_line.real / 2 * (abs(i1) ** 2 + abs(i2) ** 2)
        fault = self.fault_power()
        hpfc = self.S_s.real - self.S_r.real
        return dict(remainder=g_s.real + g_r.real - line - fault - hpfc,
                    sources=g_s.real + g_r.real, line2=line, fault=fault, hpfc=hpfc)


class TwoBusNetwork:
    """The network of the module docstring; `solve` is called once per macro step."""

    def __init__(self, data):
        self.data = data
        self._last = None  # warm start of the next Newton solve

    def admittance(self, R_f=None):
        """2x2 bus admittance (buses s, r; the middle m of line 2 eliminated) and the
        sources' Norton currents."""
        d = self.data
        y_s, y_r = 1 / (1j * d.X_s), 1 / (1j * d.X_r)
        y_h = 2 / d.Z_line  # each half of line 2
        y_mm = 2 * y_h + (0.0 if R_f is None else 1 / R_f)
        k = y_h * y_h / y_mm
        Y = np.array([[y_s + y_h - k, -k], [-k, y_r + y_h - k]], dtype=complex)
        return Y, np.array([y_s * d.E_s, y_r * d.E_r]), y_h, y_mm

    def _solution(self, V, S_s, S_r, R_f, iterations):
        _, _, y_h, y_mm = self.admittance(R_f)
        V_m = y_h * (V[0] + V[1]) / y_mm
        self._last = V.copy()
        return Solution(complex(V[0]), complex(V[1]), complex(V_m), complex(S_s),
                        complex(S_r), R_f, iterations, self.data)

    def solve_currents(self, I_s, I_r, R_f=None):
        """Linear solve with the HPFC as current injections: I_s drawn from bus s, I_r
        delivered into bus r (network pu, complex)."""
        Y, I_src, _, _ = self.admittance(R_f)
        V = np.linalg.solve(Y, I_src + np.array([-I_s, I_r]))
        if not np.all(np.isfinite(V)) or np.any(np.abs(V) == 0):
            raise NetworkDidNotConverge(f"two-bus network: singular current-injection solve "
                                        f"(R_f = {R_f}, I_s = {I_s:.4g}, I_r = {I_r:.4g})")
        S_s = V[0] * np.conj(I_s)
        S_r = V[1] * np.conj(I_r)
        return self._solution(V, S_s, S_r, R_f, 0)

    def solve_powers(self, S_s, S_r, R_f=None, start=None):
        """Newton on the complex bus voltages with constant-power injections S_s (drawn at
        bus s) and S_r (delivered into bus r). Starts from `start`, else the last solution,
        else the network without the HPFC; retries once from the latter. Raises
        NetworkDidNotConverge with the operating point if neither converges."""
        Y, I_src, _, _ = self.admittance(R_f)
        S_inj = np.array([-complex(S_s), complex(S_r)])  # injected into the network
        no_load = np.linalg.solve(Y, I_src)
        starts = [start if start is not None else self._last, no_load]
        worst = None
        for V0 in starts:
            if V0 is None:
                continue
            V, it, res = _newton(Y, I_src, S_inj, np.array(V0, dtype=complex))
            if V is not None:
                return self._solution(V, S_s, S_r, R_f, it)
            worst = res
        raise NetworkDidNotConverge(
            f"two-bus network: Newton did not converge in {NEWTON_MAX_ITER} iterations "
            f"(residual {worst:.3g} pu) with the HPFC drawing S_s = {complex(S_s):.4f} at bus s "
            f"and delivering S_r = {complex(S_r):.4f} at bus r, R_f = {R_f}: no network solution "
            "with these constant-power injections (beyond the network's transfer limit?)")


def _newton(Y, I_src, S_inj, V):
    """Solve Y V = I_src + conj(S_inj / V) by Newton with a backtracking line search on the
    residual. Returns (V, iterations, residual) or (None, iterations, residual)."""

    def residual(V):
        return Y @ V - I_src - np.conj(S_inj / V)

    F = residual(V)
    r = float(np.max(np.abs(F)))
    for it in range(1, NEWTON_MAX_ITER + 1):
        if not math.isfinite(r):
            return None, it, r
        if r < NEWTON_TOL:
            return V, it - 1, r
        # F(V) is not holomorphic: dF = A dV + B conj(dV), A = Y, B = diag(conj(S)/conj(V)^2)
        A = Y
        B = np.diag(np.conj(S_inj) / np.conj(V) ** 2)
        J = np.block([[(A + B).real, (1j * (A - B)).real], [(A + B).imag, (1j * (A - B)).imag]])
        try:
            dx = np.linalg.solve(J, -np.concatenate([F.real, F.imag]))
        except np.linalg.LinAlgError:
            return None, it, r
        dV = dx[:2] + 1j * dx[2:]
        lam = 1.0
        while lam > 1e-4:
            V_new = V + lam * dV
            if np.all(np.abs(V_new) > 1e-6):
                F_new = residual(V_new)
                r_new = float(np.max(np.abs(F_new)))
                if r_new < r or r_new < NEWTON_TOL:
                    break
            lam /= 2
        else:
            return None, it, r
        V, F, r = V_new, F_new, r_new
    return (V, NEWTON_MAX_ITER, r) if r < NEWTON_TOL else (None, NEWTON_MAX_ITER, r)


# ---------------------------------------------------------------- the data and how they follow

def design_sources(S_s, S_r, X_s, X_r, delta, V=1.0, Z_line=LINE_Z):
    """The source phasors E_s, E_r that put bus s at V /_ 0 and bus r at V /_ -delta with the
    HPFC drawing S_s at s and delivering S_r at r: line 2 then carries (V_s - V_r) / Z, and
    each source supplies its bus's net current through its reactance. Exact, no iteration."""
    V_s, V_r = complex(V), V * cmath.exp(-1j * delta)
    I_2 = (V_s - V_r) / Z_line
    I_s = I_2 + (S_s / V_s).conjugate()   # from E_s into bus s
    I_r = I_2 + (S_r / V_r).conjugate()   # from bus r into E_r
    return TwoBusData(E_s=V_s + 1j * X_s * I_s, E_r=V_r - 1j * X_r * I_r, X_s=X_s, X_r=X_r,
                      Z_line=Z_line)


def retained(V_s, V_r):
    """The retained voltage at the HPFC's terminals: the mean of |v_s| and |v_r| (the HPFC
    draws at s and injects at r, so |v_s| sags more than |v_r|; both are reported)."""
    return 0.5 * (abs(V_s) + abs(V_r))


def fault_resistance(data, S_s, S_r, target, injection="current", lo=1e-6, hi=10.0):
    """R_f for which the retained voltage (`retained`) at the first step of the fault is
    `target`, with the HPFC's pre-fault injections held: "current", the currents S_s, S_r
    mean at the pre-fault voltages (what the coupling of master.py gives the network at
    the fault's first step), or "power", S_s and S_r themselves. Bisection on log R_f (the
    retained voltage rises with R_f)."""
    net = TwoBusNetwork(data)
    pre = net.solve_powers(S_s, S_r)
    I_s, I_r = (S_s / pre.V_s).conjugate(), (S_r / pre.V_r).conjugate()

    def v(R_f):
        if injection == "power":
            sol = net.solve_powers(S_s, S_r, R_f, start=np.array([pre.V_s, pre.V_r]))
        else:
            sol = net.solve_currents(I_s, I_r, R_f)
        return retained(sol.V_s, sol.V_r)

    if not v(lo) < target < v(hi):
        raise ValueError(f"a retained voltage of {target} pu is outside [{v(lo):.3f}, {v(hi):.3f}] "
                         f"for R_f in [{lo}, {hi}] with {data.describe()}")
    a, b = math.log(lo), math.log(hi)
    for _ in range(80):
        c = 0.5 * (a + b)
        if v(math.exp(c)) < target:
            a = c
        else:
            b = c
    return math.exp(0.5 * (a + b))


# ---------------------------------------------------------------- scenario 2's data

# Before the fault v_s leads v_r by 5 deg: the load angle of scenario 1 (|delta| = 5 deg).
DELTA = math.radians(5.0)
# Both sources behind 0.25 pu (short-circuit ratio 4 on 100 MVA): weak enough that a fault
# at the middle of line 2 can pull the HPFC's terminals down to 0.3 pu (it cannot for
# X <= 0.2: even a bolted fault keeps their mean above 0.3 pu).
X_SOURCE = 0.25
# What the HPFC draws at s and delivers at r in its initial steady state with P* = 1,
# Q* = 0 at v_s = 1 /_ 0, v_r = 1 /_ -5 deg (measured from the FMU at
# fmi2ExitInitializationMode, both modes: P_s = 1.0600, Q_s = 8e-5; P_r = 1, Q_r = 0).
HPFC_DESIGN_INJECTIONS = (complex(1.0600, 0.0), complex(1.0, 0.0))
PAPER_RETAINED = 0.5  # the paper's fault (Fig. 8)
DEEP_RETAINED = 0.3   # the deeper fault


def scenario_data():
    """The network: sources designed (`design_sources`) for v_s = 1 /_ 0, v_r = 1 /_ -5 deg
    with the HPFC's initial injections."""
    S_s, S_r = HPFC_DESIGN_INJECTIONS
    return design_sources(S_s, S_r, X_SOURCE, X_SOURCE, DELTA)


def scenario_fault(retained_voltage, data=None, t_on=0.2, duration=0.1, name=None):
    """The fault whose R_f gives `retained_voltage` at the HPFC's terminals at its first
    step (`fault_resistance`, current injection)."""
    data = data or scenario_data()
    R_f = fault_resistance(data, *HPFC_DESIGN_INJECTIONS, retained_voltage)
    return Fault(R_f=R_f, t_on=t_on, duration=duration,
                 name=name or f"fault to {retained_voltage:g} pu")


def paper_fault(data=None, **kw):
    return scenario_fault(PAPER_RETAINED, data, **dict(dict(name="paper fault (0.5 pu)"), **kw))


def deep_fault(data=None, **kw):
    return scenario_fault(DEEP_RETAINED, data, **dict(dict(name="deep fault (0.3 pu)"), **kw))
