"""The HPFC model of docs/model.md written the way a user would without the FMU: NumPy + SciPy.

This is the benchmark's baseline, an independent implementation from the model's
description (docs/model.md, sections 1-7), not a port of fmu-core:

- plant: the 9 states of section 2.1 with the +10 % plant column of Table 1, v_dc integrated
  directly (C_dc v_dc dv_dc/dt = -(P_sh1 + P_sh2));
- references: section 3 (Eq. 6, VSC2 with ic_hat and active damping k_ad, VSC1 DC-voltage PI
  with power feed-forward), the nominal column of Table 1 in the controllers;
- controllers: FT-C and ECN-C with tanh (Eq. 28), PI-C with its integrators (section 4);
  DFT-C is left out (its plain sign has no meaning for an ODE solver);
- the adaptive observer of section 6 with the 1 ms filter on its estimate (decentralised);
- the steady-state start of section 7 and the performance integrals of section 7 as states.

The whole closed loop is one ODE handed to scipy.integrate.solve_ivp, restarted at each
input step of scenario 1. Everything is plain Python floats inside the right-hand side:
with 2-vectors NumPy's per-call cost would dominate.

    python hpfc_scipy.py [--observer] [--controller FT-C] [--method Radau] [--rtol 1e-6]
"""

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

F0 = 50.0
W = 2.0 * math.pi * F0

# Table 1 (pu): R_sh1, X_sh1, R_sh2, X_sh2, R, X, 1/(w C_dc), C.
NOMINAL = dict(r_sh1=0.015, x_sh1=0.15, r_sh2=0.015, x_sh2=0.15,
               r_line=0.05, x_line=0.25, x_dc=0.5, c_series=3e-6)
PLANT = {k: v * 1.1 for k, v in NOMINAL.items()}

# Tables 2 and 3, sections 4 and 6.
GAINS = dict(mu=1.0, rho=1.0, beta=1.0, alpha=7.0 / 9.0, eps=30.0, g_m=0.1,
             kp1=0.27, ki1=6.13, kp2=0.3, ki2=6.56,
             kp_dc=0.5, ki_dc=10.0, v_dc_ref=1.0, k_ad=1.0,
             rho_x=1e6, rho_th=1e6, m_obs=100.0, tau_f=1e-3, v_nom=1.0)

CONTROLLERS = ("FT-C", "ECN-C", "PI-C")

# Scenario 1 (section 9): (start, P*, Q*, Vr_angle); Vr_angle = -delta.
SCENARIO1 = [
    (0.0, 0.8, -0.5, math.radians(5.0)),
    (0.1, 1.2, -0.8, math.radians(5.0)),
    (0.3, 1.0, 0.0, math.radians(5.0)),
    (0.5, 1.0, 0.0, math.radians(-5.0)),
]
T_END = 0.7
T_A, T_B = 0.3, 0.7  # metric window

# State layout.
I_D, I_Q, SH1_D, SH1_Q, SH2_D, SH2_Q, VC_D, VC_Q, VDC, XDC = range(10)
XPI = 10  # 4 PI-C integrators: sh1 d, q, sh2 d, q
MET = 14  # int e_P^2, |e_P|, (t-t_a)|e_P|, same for Q, u1d^2, u1q^2, u2d^2, u2q^2
OBS = 24  # S_x (4, row-major), Lambda (4), S_th (4), z_hat (2), theta_hat (2), v_r^u (2)
N_CEN, N_DEC = OBS, OBS + 18


def circuit(b):
    """Inductances and capacitances of a Table 1 column."""
    return dict(r_sh1=b["r_sh1"], l_sh1=b["x_sh1"] / W, r_sh2=b["r_sh2"], l_sh2=b["x_sh2"] / W,
                r=b["r_line"], l=b["x_line"] / W, c=b["c_series"], c_dc=1.0 / (b["x_dc"] * W))


PC = circuit(PLANT)
NC = circuit(NOMINAL)


def inv2(a, b, c, d):
    """Inverse of [[a, b], [c, d]] as a tuple."""
    det = a * d - b * c
    return d / det, -b / det, -c / det, a / det


def make_rhs(controller, observer, p_ref, q_ref, vr_angle, in_window,
             vs_mag=1.0, vs_angle=0.0, vr_mag=1.0, qsh1_ref=0.0):
    """The closed loop's right-hand side for inputs held constant."""
    g = GAINS
    vsd, vsq = vs_mag * math.cos(vs_angle), vs_mag * math.sin(vs_angle)
    vrd, vrq = vr_mag * math.cos(vr_angle), vr_mag * math.sin(vr_angle)
    vs2 = vsd * vsd + vsq * vsq
    vs_abs = math.sqrt(vs2)
    R, L, C = PC["r"], PC["l"], PC["c"]
    R1, L1, R2, L2, CDC = PC["r_sh1"], PC["l_sh1"], PC["r_sh2"], PC["l_sh2"], PC["c_dc"]
    Rh1, Lh1, Rh2, Lh2, Ch = NC["r_sh1"], NC["l_sh1"], NC["r_sh2"], NC["l_sh2"], NC["c"]
    mu, rho, beta, alpha, eps, gm = (g[k] for k in ("mu", "rho", "beta", "alpha", "eps", "g_m"))
    kp1, ki1, kp2, ki2 = g["kp1"], g["ki1"], g["kp2"], g["ki2"]
    kpdc, kidc, vdc_ref, kad = g["kp_dc"], g["ki_dc"], g["v_dc_ref"], g["k_ad"]
    pi_c = controller == "PI-C"
    finite_time = controller == "FT-C"
    rg = rho * gm
    tanh, copysign = math.tanh, math.copysign
    # Observer constants (nominal line).
    a_z = -NC["r"] / NC["l"]
    inv_l = 1.0 / NC["l"]
    m, rho_x, rho_th, tau_f = g["m_obs"], g["rho_x"], g["rho_th"], g["tau_f"]
    n = N_DEC if observer else N_CEN

    def corr(e):
        """mu e + rho g_m tanh(eps e) [+ beta sig^alpha(e)] (Eqs. 14, 23, 28)."""
        v = mu * e + rg * tanh(eps * e)
        if finite_time and e != 0.0:
            v += beta * copysign(abs(e) ** alpha, e)
        return v

    def rhs(t, y):
        i_d, i_q, a_d, a_q, b_d, b_q, vcd, vcq, vdc, xdc = y[:10]
        dy = np.zeros(n)
        v2d, v2q = vsd - vcd, vsq - vcq
        if observer:
            rud, ruq = y[OBS + 16], y[OBS + 17]
        else:
            rud, ruq = vrd, vrq
        # Eq. 6 with the believed v_r.
        k = (2.0 / 3.0) / (rud * rud + ruq * ruq)
        ird, irq = k * (p_ref * rud + q_ref * ruq), k * (p_ref * ruq - q_ref * rud)
        # VSC2: i* - ic_hat + k_ad (i_c - ic_hat), ic_hat = j w C_hat v_c.
        icd, icq = i_d - b_d, i_q - b_q
        hcd, hcq = -W * Ch * vcq, W * Ch * vcd
        r2d = ird - hcd + kad * (icd - hcd)
        r2q = irq - hcq + kad * (icq - hcq)
        # VSC1: P_ff feed-forward and DC PI along v_s, Q_sh1* across.
        pff = 1.5 * (v2d * b_d + v2q * b_q)
        dc = kpdc * (vdc_ref - vdc) + kidc * xdc
        ks = (2.0 / 3.0) / vs2
        r1d = ks * (-pff * vsd + qsh1_ref * vsq) - dc * vsd / vs_abs
        r1q = ks * (-pff * vsq - qsh1_ref * vsd) - dc * vsq / vs_abs
        e1d, e1q, e2d, e2q = a_d - r1d, a_q - r1q, b_d - r2d, b_q - r2q
        # Cross terms c_d = w L_hat i_q, c_q = -w L_hat i_d of each converter.
        c1d, c1q = W * Lh1 * a_q, -W * Lh1 * a_d
        c2d, c2q = W * Lh2 * b_q, -W * Lh2 * b_d
        if pi_c:
            u1d = vsd - c1d - kp1 * e1d - ki1 * y[XPI]
            u1q = vsq - c1q - kp1 * e1q - ki1 * y[XPI + 1]
            u2d = v2d - c2d - kp2 * e2d - ki2 * y[XPI + 2]
            u2q = v2q - c2q - kp2 * e2q - ki2 * y[XPI + 3]
            dy[XPI:XPI + 4] = (e1d, e1q, e2d, e2q)
        else:
            u1d = Rh1 * a_d - c1d + vsd - corr(e1d)
            u1q = Rh1 * a_q - c1q + vsq - corr(e1q)
            u2d = Rh2 * b_d - c2d + v2d - corr(e2d)
            u2q = Rh2 * b_q - c2q + v2q - corr(e2q)
        # Plant (section 2.1).
        dy[I_D] = (-R * i_d + W * L * i_q + v2d - vrd) / L
        dy[I_Q] = (-R * i_q - W * L * i_d + v2q - vrq) / L
        dy[SH1_D] = (-R1 * a_d + W * L1 * a_q + u1d - vsd) / L1
        dy[SH1_Q] = (-R1 * a_q - W * L1 * a_d + u1q - vsq) / L1
        dy[SH2_D] = (-R2 * b_d + W * L2 * b_q + u2d - v2d) / L2
        dy[SH2_Q] = (-R2 * b_q - W * L2 * b_d + u2q - v2q) / L2
        dy[VC_D] = (icd + W * C * vcq) / C
        dy[VC_Q] = (icq - W * C * vcd) / C
        dy[VDC] = -1.5 * (u1d * a_d + u1q * a_q + u2d * b_d + u2q * b_q) / (CDC * vdc)
        dy[XDC] = vdc_ref - vdc
        if in_window:
            e_p = 1.5 * (vrd * i_d + vrq * i_q) - p_ref
            e_q = 1.5 * (vrq * i_d - vrd * i_q) - q_ref
            age = t - T_A
            dy[MET:MET + 10] = (e_p * e_p, abs(e_p), age * abs(e_p),
                                e_q * e_q, abs(e_q), age * abs(e_q),
                                u1d * u1d, u1q * u1q, u2d * u2d, u2q * u2q)
        if observer:
            o = y[OBS:]
            s11, s12, s21, s22 = o[0], o[1], o[2], o[3]
            l11, l12, l21, l22 = o[4], o[5], o[6], o[7]
            t11, t12, t21, t22 = o[8], o[9], o[10], o[11]
            zd, zq, thd, thq, fd, fq = o[12], o[13], o[14], o[15], o[16], o[17]
            # Az = [[a, w], [-w, a]], Phi = -I / L_hat.
            # S_x' = -rho_x S_x - Az^T S_x - S_x Az + m I
            at_s11 = a_z * s11 - W * s21
            at_s12 = a_z * s12 - W * s22
            at_s21 = W * s11 + a_z * s21
            at_s22 = W * s12 + a_z * s22
            s_a11 = s11 * a_z - s12 * W
            s_a12 = s11 * W + s12 * a_z
            s_a21 = s21 * a_z - s22 * W
            s_a22 = s21 * W + s22 * a_z
            dsx = (-rho_x * s11 - at_s11 - s_a11 + m, -rho_x * s12 - at_s12 - s_a12,
                   -rho_x * s21 - at_s21 - s_a21, -rho_x * s22 - at_s22 - s_a22 + m)
            x11, x12, x21, x22 = inv2(s11, s12, s21, s22)  # S_x^-1
            # Lambda' = (Az - m S_x^-1) Lambda + Phi
            b11, b12, b21, b22 = a_z - m * x11, W - m * x12, -W - m * x21, a_z - m * x22
            dl = (b11 * l11 + b12 * l21 - inv_l, b11 * l12 + b12 * l22,
                  b21 * l11 + b22 * l21, b21 * l12 + b22 * l22 - inv_l)
            # S_th' = -rho_th S_th + m Lambda^T Lambda
            dst = (-rho_th * t11 + m * (l11 * l11 + l21 * l21),
                   -rho_th * t12 + m * (l11 * l12 + l21 * l22),
                   -rho_th * t21 + m * (l12 * l11 + l22 * l21),
                   -rho_th * t22 + m * (l12 * l12 + l22 * l22))
            y11, y12, y21, y22 = inv2(t11, t12, t21, t22)  # S_th^-1
            # K2 = m S_th^-1 Lambda^T, K1 = m (Lambda S_th^-1 Lambda^T + S_x^-1)
            k2_11 = m * (y11 * l11 + y12 * l12)
            k2_12 = m * (y11 * l21 + y12 * l22)
            k2_21 = m * (y21 * l11 + y22 * l12)
            k2_22 = m * (y21 * l21 + y22 * l22)
            k1_11 = l11 * k2_11 + l12 * k2_21 + m * x11
            k1_12 = l11 * k2_12 + l12 * k2_22 + m * x12
            k1_21 = l21 * k2_11 + l22 * k2_21 + m * x21
            k1_22 = l21 * k2_12 + l22 * k2_22 + m * x22
            nd, nq = i_d - zd, i_q - zq  # innovation z - z_hat, z = line current
            dzd = a_z * zd + W * zq + inv_l * v2d - inv_l * thd + k1_11 * nd + k1_12 * nq
            dzq = -W * zd + a_z * zq + inv_l * v2q - inv_l * thq + k1_21 * nd + k1_22 * nq
            dthd = k2_11 * nd + k2_12 * nq
            dthq = k2_21 * nd + k2_22 * nq
            if tau_f > 0.0:
                dfd, dfq = (thd - fd) / tau_f, (thq - fq) / tau_f
            else:
                raise ValueError("tau_f = 0 is not modelled by the baseline")
            dy[OBS:] = (*dsx, *dl, *dst, dzd, dzq, dthd, dthq, dfd, dfq)
        return dy

    return rhs


def initial_state(controller, observer, p_ref, q_ref, vr_angle, vs_mag=1.0, vs_angle=0.0,
                  vr_mag=1.0, qsh1_ref=0.0):
    """The steady state of the t = 0 references (section 7)."""
    g = GAINS
    vs = vs_mag * np.array([math.cos(vs_angle), math.sin(vs_angle)])
    vr = vr_mag * np.array([math.cos(vr_angle), math.sin(vr_angle)])

    def jw(x):  # j x in dq
        return np.array([-x[1], x[0]])

    def power_current(p, q, v):  # Eq. 6
        k = (2.0 / 3.0) / (v @ v)
        return k * np.array([p * v[0] + q * v[1], p * v[1] - q * v[0]])

    i = power_current(p_ref, q_ref, vr)
    v2 = vr + PC["r"] * i + W * PC["l"] * jw(i)
    vc = vs - v2
    ic = W * PC["c"] * jw(vc)
    ish2 = i - ic
    u2 = v2 + PC["r_sh2"] * ish2 + W * PC["l_sh2"] * jw(ish2)
    p_sh2 = 1.5 * (u2 @ ish2)
    # VSC1: along v_s the root near 0 of 1.5 (|v_s| a + R_sh1 (a^2 + b^2)) = -P_sh2.
    vs_abs = math.sqrt(vs @ vs)
    along = vs / vs_abs
    across = np.array([along[1], -along[0]])
    b = (2.0 / 3.0) * qsh1_ref / vs_abs
    c = PC["r_sh1"] * b * b + p_sh2 / 1.5
    a = -2.0 * c / (vs_abs + math.sqrt(vs_abs * vs_abs - 4.0 * PC["r_sh1"] * c))
    ish1 = a * along + b * across
    u1 = vs + PC["r_sh1"] * ish1 + W * PC["l_sh1"] * jw(ish1)

    y = np.zeros(N_DEC if observer else N_CEN)
    y[I_D:I_Q + 1], y[SH1_D:SH1_Q + 1], y[SH2_D:SH2_Q + 1], y[VC_D:VC_Q + 1] = i, ish1, ish2, vc
    y[VDC] = g["v_dc_ref"]
    # x_dc: the DC PI's reference along v_s equals a (v_dc = v_dc*, so only Ki_dc x_dc acts).
    pff = 1.5 * (v2 @ ish2)
    ref1_ff = power_current(-pff, qsh1_ref, vs)
    y[XDC] = (ref1_ff @ along - a) / g["ki_dc"]
    if observer:
        y[OBS:OBS + 12] = (1, 0, 0, 1) * 3
        y[OBS + 12:OBS + 14] = i
        y[OBS + 14:OBS + 18] = (g["v_nom"], 0.0, g["v_nom"], 0.0)
    if controller == "PI-C":
        vru = np.array([g["v_nom"], 0.0]) if observer else vr
        iref = power_current(p_ref, q_ref, vru)
        hc = W * NC["c"] * jw(vc)
        ref2 = iref - hc + g["k_ad"] * (ic - hc)
        # The DC PI takes Ki_dc x_dc = ref1_ff . along - a off the feed-forward.
        ref1 = ref1_ff - (ref1_ff @ along - a) * along
        for at, cur, ref, vt, u, lh, kp, ki in (
                (XPI, ish1, ref1, vs, u1, NC["l_sh1"], g["kp1"], g["ki1"]),
                (XPI + 2, ish2, ref2, v2, u2, NC["l_sh2"], g["kp2"], g["ki2"])):
            cross = -W * lh * jw(cur)
            y[at:at + 2] = (vt - cross - kp * (cur - ref) - u) / ki
    return y


def power_r(y, vr_angle, vr_mag=1.0):
    """P_r = 1.5 v_r . i for states y (columns)."""
    return 1.5 * vr_mag * (math.cos(vr_angle) * y[I_D] + math.sin(vr_angle) * y[I_Q])


def run_scenario1(controller="FT-C", observer=False, method="Radau", rtol=1e-6, atol=1e-8,
                  dt_out=1e-4):
    """Scenario 1 segment by segment. Returns (t, P_r) on the dt_out grid, the final
    state and the number of right-hand side evaluations."""
    y = initial_state(controller, observer, *SCENARIO1[0][1:])
    times, p_r = [0.0], [power_r(y, SCENARIO1[0][3])]
    nfev = 0
    for k, (t0, p, q, ang) in enumerate(SCENARIO1):
        t1 = SCENARIO1[k + 1][0] if k + 1 < len(SCENARIO1) else T_END
        n0, n1 = round(t0 / dt_out), round(t1 / dt_out)
        t_eval = np.arange(n0 + 1, n1 + 1) * dt_out
        t_eval[-1] = t1
        # An event time is always a segment boundary, so the window flag is constant.
        rhs = make_rhs(controller, observer, p, q, ang, in_window=T_A <= t0 < T_B)
        sol = solve_ivp(rhs, (t0, t1), y, method=method, t_eval=t_eval, rtol=rtol, atol=atol)
        if sol.status != 0:
            raise RuntimeError(f"solve_ivp failed at t = {t0}..{t1}: {sol.message}")
        nfev += sol.nfev
        times.extend(sol.t)
        p_r.extend(power_r(sol.y, ang))
        y = sol.y[:, -1]
    return np.array(times), np.array(p_r), y, nfev


def measures(y):
    """MISE, MIAE, MITAE of P and Q over the window (section 7)."""
    td = T_B - T_A
    names = ("MISE_P", "MIAE_P", "MITAE_P", "MISE_Q", "MIAE_Q", "MITAE_Q")
    return {n: y[MET + k] / td for k, n in enumerate(names)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--observer", action="store_true")
    ap.add_argument("--controller", default="FT-C", choices=CONTROLLERS)
    ap.add_argument("--method", default="Radau")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=1e-8)
    a = ap.parse_args()
    t0 = time.perf_counter()
    t, p, y, nfev = run_scenario1(a.controller, a.observer, a.method, a.rtol, a.atol)
    dt = time.perf_counter() - t0
    print(f"{a.controller} observer={a.observer} {a.method} rtol={a.rtol} atol={a.atol}: "
          f"{dt:.2f} s, {nfev} evaluations, P_r(0.7) = {p[-1]:.6f}, {measures(y)}")


if __name__ == "__main__":
    main()
