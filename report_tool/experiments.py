"""The experiments of the report: task specifications (what each FMU run does) and the
analysis of their results (the numbers the figures, tables and verdicts use)."""

import io
import math
import zipfile

import numpy as np

CONTROLLERS = {"FT-C": 1, "ECN-C": 2, "DFT-C": 3, "PI-C": 4}
COMPARED = ("FT-C", "ECN-C", "PI-C")  # the paper's Figs. 3-5 and Tables 4-5
MODES = {"centralised": False, "decentralised": True}  # value: the `observer` parameter
INPUTS = ("Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle", "P_ref", "Q_ref", "Qsh1_ref")
MEASURES = ("MISE_P", "MIAE_P", "MITAE_P", "MISE_Q", "MIAE_Q", "MITAE_Q")
EFFORTS = ("effort_u1_d", "effort_u1_q", "effort_u2_d", "effort_u2_q")
TRACE = (
    "P_r", "Q_r", "P_s", "Q_s", "i_d", "i_q", "i_sh1d", "i_sh1q", "i_sh2d", "i_sh2q",
    "v_cd", "v_cq", "v_dc", "u1_d", "u1_q", "u2_d", "u2_q", "i_ref_d", "i_ref_q",
    "i_sh1_ref_d", "i_sh1_ref_q", "i_sh2_ref_d", "i_sh2_ref_q", "vr_hat_d", "vr_hat_q",
    "vr_u_d", "vr_u_q", "vr_err_d", "vr_err_q", "V_lyapunov",
) + MEASURES + EFFORTS
OBSERVER_LOCALS = ("state.S_x11", "state.S_x12", "state.S_x21", "state.S_x22",
                   "state.S_th11", "state.S_th12", "state.S_th21", "state.S_th22")
PLANT = ("R_sh1", "X_sh1", "R_sh2", "X_sh2", "R_line", "X_line", "X_dc", "C_series")
NOMINAL = {"R_sh1": 0.015, "X_sh1": 0.15, "R_sh2": 0.015, "X_sh2": 0.15, "R_line": 0.05,
           "X_line": 0.25, "X_dc": 0.5, "C_series": 3e-6}
F0 = 50.0
W = 2 * math.pi * F0
L_SH = NOMINAL["X_sh1"] / W  # L_hat of a converter channel, pu s
SOLVER_STEP = 5e-6
T_EPS = 1e-9


class Config:
    """Sizes of the experiments: the full report or the reduced --quick one."""

    def __init__(self, quick, mc_samples=None, seed=2017):
        self.quick = quick
        self.seed = seed
        self.mc_samples = mc_samples if mc_samples is not None else (2 if quick else 250)
        if quick:
            self.betas = [0.2, 1.0, 5.0]
            self.alphas = [0.3, 0.5, 0.8]
            self.qsh1_steps = [0.75]
            self.fine_interval = 2e-5
            self.ident_h, self.ident_record = 2e-5, 0.2
            self.ieee30_duration = 1.0
        else:
            self.betas = list(np.round(np.logspace(-1, math.log10(5.0), 8), 4))
            self.alphas = list(np.round(np.linspace(0.1, 0.9, 9), 3))
            self.qsh1_steps = [0.75, 0.15]
            self.fine_interval = 5e-6
            self.ident_h, self.ident_record = 5e-6, 0.3
            self.ieee30_duration = 5.0
        self.gains = [1, 10, 100]
        self.delays = [0.01, 0.1]


# ---------------------------------------------------------------- input tables

def table(rows):
    """fmpy input table from rows (time, Vs_mag, Vs_angle, Vr_mag, Vr_angle, P_ref,
    Q_ref, Qsh1_ref); a repeated time is a step (the later row applies from then on)."""
    return np.array([tuple(float(x) for x in r) for r in rows],
                    dtype=[(n, np.float64) for n in ("time",) + INPUTS])


def scenario1_table(fmu_path):
    with zipfile.ZipFile(fmu_path) as z:
        data = z.read("resources/scenario1_input.csv")
    t = np.genfromtxt(io.BytesIO(data), delimiter=",", names=True, dtype=np.float64)
    return t[["time"] + list(INPUTS)].copy()


def held(tab, name, t):
    i = np.searchsorted(tab["time"], np.asarray(t) + T_EPS, side="right") - 1
    return tab[name][np.clip(i, 0, len(tab) - 1)]


OPERATING = {"Vs_mag": 1.0, "Vs_angle": 0.0, "Vr_mag": 1.0, "Vr_angle": math.radians(5),
             "P_ref": 0.8, "Q_ref": -0.5, "Qsh1_ref": 0.0}


def steps(stop, events, base=None):
    """Table holding `base` inputs (default: the FMU's t = 0 operating point) with
    events [(t, {input: value})] applied as steps."""
    cur = dict(OPERATING if base is None else base)
    rows = [[0.0] + [cur[n] for n in INPUTS]]
    for t, change in events:
        rows.append([t] + [cur[n] for n in INPUTS])
        cur.update(change)
        rows.append([t] + [cur[n] for n in INPUTS])
    rows.append([stop] + [cur[n] for n in INPUTS])
    return table(rows)


def plant_nominal():
    return {f"plant.{p}": v for p, v in NOMINAL.items()}


# ---------------------------------------------------------------- task specs

def scenario1_specs(s1, modes=MODES, controllers=CONTROLLERS):
    specs = []
    for mode, obs in modes.items():
        for name, code in controllers.items():
            out = TRACE + (OBSERVER_LOCALS if obs else ())
            specs.append({"tag": ("s1", mode, name), "stop_time": 0.7, "output_interval": 1e-4,
                          "start_values": {"controller": code, "observer": obs},
                          "input": s1, "outputs": out, "keep": "trace"})
    return specs


def fine_specs(cfg, s1):
    """Fig. 6: FT-C and DFT-C sampled finely enough to see DFT-C's chattering."""
    return [{"tag": ("fine", name), "stop_time": 0.7, "output_interval": cfg.fine_interval,
             "start_values": {"controller": CONTROLLERS[name], "observer": False},
             "input": s1, "outputs": ("P_r", "Q_r", "v_dc", "u1_d", "u2_d", "u2_q"),
             "keep": "trace"} for name in ("FT-C", "DFT-C")]


T_STEP12 = 1e-3  # time of the current-reference step of the settling-time experiment
SETTLE_FRACTION = 0.02  # settled: |e| below 2 % of |e(0)| from then on


def bound_T(e0, beta, alpha):
    """docs/model.md section 4: one channel, mu = rho = 0: T = L |e0|^(1-a) / (b (1-a))."""
    return L_SH * abs(e0) ** (1 - alpha) / (beta * (1 - alpha))


def threshold_T(e0, beta, alpha, frac=SETTLE_FRACTION):
    """The same closed loop's time to reach frac |e0| (what is measured)."""
    return L_SH * (abs(e0) ** (1 - alpha) - (frac * abs(e0)) ** (1 - alpha)) / (beta * (1 - alpha))


def settling_specs(cfg):
    specs = []
    points = [("beta", b, 0.5) for b in cfg.betas] + [("alpha", 1.0, a) for a in cfg.alphas]
    for q in cfg.qsh1_steps:
        e0 = 2.0 / 3.0 * q  # |i*_sh1q step| = (2/3) Q_sh1* / v_sd, v_sd = 1
        for sweep, beta, alpha in points:
            stop = T_STEP12 + max(0.01, 3 * bound_T(e0, beta, alpha))
            sv = {"controller": 1, "observer": False, "mu": 0.0, "rho": 0.0,
                  "beta": beta, "alpha": alpha}
            sv.update(plant_nominal())
            specs.append({"tag": ("settle", sweep, beta, alpha, q), "stop_time": stop,
                          "output_interval": SOLVER_STEP, "start_values": sv,
                          "input": steps(stop, [(T_STEP12, {"Qsh1_ref": q})]),
                          "outputs": ("i_sh1q", "i_sh1_ref_q", "V_lyapunov"), "keep": "trace"})
    return specs


def mc_samples(cfg):
    rng = np.random.default_rng(cfg.seed)
    f = rng.uniform(0.9, 1.1, size=(cfg.mc_samples, len(PLANT)))
    return [{f"plant.{p}": NOMINAL[p] * f[i, j] for j, p in enumerate(PLANT)}
            for i in range(cfg.mc_samples)]


def mc_specs(cfg, s1, samples):
    specs = []
    for i, plant in enumerate(samples):
        for name, code in CONTROLLERS.items():
            sv = {"controller": code, "observer": False}
            sv.update(plant)
            specs.append({"tag": ("mc", i, name), "stop_time": 0.7, "output_interval": 0.01,
                          "start_values": sv, "input": s1, "outputs": MEASURES, "keep": "final"})
    return specs


# Fig. 13. "The control gain" K of the paper is read as a factor on the feedback gains of
# the current regulator: PI-C with Kp, Ki of both converters times K, and ECN-C with
# mu = K (its linear gain; rho g_m eps = 3 stays). FT-C's sig^alpha term has an infinite
# small-signal gain at e = 0, so it has no linearisation to draw a Bode diagram of.
FAMILIES = {
    "PI-C": (4, lambda k: {"Kp1": 0.27 * k, "Ki1": 6.13 * k, "Kp2": 0.3 * k, "Ki2": 6.56 * k}),
    "ECN-C": (2, lambda k: {"mu": float(k)}),
}
DELTA_STEP_AT = 0.05


def ident_specs(cfg):
    specs = []
    for fam, (code, gains) in FAMILIES.items():
        for k in cfg.gains:
            sv = {"controller": code, "observer": False}
            sv.update(gains(k))
            specs.append({"tag": ("ident", fam, k, "P_ref", 0.0), "start_values": sv,
                          "inputs": {}, "settle": 0.02, "input": "P_ref", "delta": 1e-3,
                          "h": cfg.ident_h, "record": cfg.ident_record,
                          "outputs": ("P_r", "Q_r", "i_d", "i_q")})
            for tau in [0.0] + cfg.delays:
                sv2 = dict(sv, comm_delay=tau)
                specs.append({"tag": ("ident", fam, k, "Vr_angle", tau), "start_values": sv2,
                              "inputs": {}, "settle": 0.02, "input": "Vr_angle",
                              "delta": 1e-3, "h": cfg.ident_h,
                              "record": max(cfg.ident_record, tau + 0.15),
                              "outputs": ("P_r", "Q_r")})
    return specs


def delay_run_specs(cfg):
    """Time-domain check of the paper's 'unstable for 100 ms and gain 100': centralised,
    comm_delay = 0.1 s, K = 100, the load-angle step of scenario 1 (+5 -> -5 deg)."""
    tab = steps(0.4, [(DELTA_STEP_AT, {"Vr_angle": math.radians(-5)})])
    specs = []
    for fam, (code, gains) in FAMILIES.items():
        for k, tau in ((100, 0.0), (100, 0.1), (1, 0.1)):
            sv = {"controller": code, "observer": False, "comm_delay": tau}
            sv.update(gains(k))
            specs.append({"tag": ("delay", fam, k, tau), "stop_time": 0.4,
                          "output_interval": 1e-4, "start_values": sv, "input": tab,
                          "outputs": ("P_r", "Q_r", "v_dc", "i_d", "i_q", "u2_d", "vr_u_d"),
                          "keep": "trace"})
    return specs


# ---------------------------------------------------------------- analysis helpers

def window(t, a, b):
    return (t >= a - T_EPS) & (t <= b + T_EPS)


def settle_after(t, err, t0, t1, band):
    """Time from t0 until |err| stays below band (up to t1); inf if it never does."""
    m = window(t, t0, t1)
    tt, ee = t[m], np.abs(err[m])
    bad = np.nonzero(ee >= band)[0]
    if len(bad) == 0:
        return 0.0
    if bad[-1] + 1 >= len(tt):
        return math.inf
    return float(tt[bad[-1] + 1] - t0)


def scenario_step_metrics(r, s1):
    """Overshoot and 2 % settling of P_r, Q_r and of the line-current error after the
    reference steps at 0.1 and 0.3 s, and the P/Q deviation at the 0.5 s angle step."""
    t = r["time"]
    P, Q = held(s1, "P_ref", t), held(s1, "Q_ref", t)
    ei = np.hypot(r["i_d"] - r["i_ref_d"], r["i_q"] - r["i_ref_q"])
    out = {}
    for t0, t1 in ((0.1, 0.3), (0.3, 0.5)):
        for sig, ref in (("P", P), ("Q", Q)):
            y = r[f"{sig}_r"]
            before = float(held(s1, f"{sig}_ref", t0 - 1e-6))
            after = float(held(s1, f"{sig}_ref", t0 + 1e-6))
            d = after - before
            m = window(t, t0, t1 - 1e-4)
            over = np.max((y[m] - after) * np.sign(d)) / abs(d) * 100.0
            out[f"over_{sig}_{t0}"] = max(0.0, float(over))
            out[f"settle_{sig}_{t0}"] = settle_after(t, y - ref, t0, t1 - 1e-4,
                                                     SETTLE_FRACTION * abs(d))
        k0 = np.searchsorted(t, t0 + T_EPS)
        di = float(np.max(ei[k0:k0 + 3]))  # the reference jump the loop has to follow
        out[f"settle_i_{t0}"] = settle_after(t, ei, t0, t1 - 1e-4, SETTLE_FRACTION * di)
    m = window(t, 0.5, 0.7)
    out["dev_P_0.5"] = float(np.max(np.abs(r["P_r"][m] - P[m])))
    out["dev_Q_0.5"] = float(np.max(np.abs(r["Q_r"][m] - Q[m])))
    out["recover_P_0.5"] = settle_after(t, r["P_r"] - P, 0.5, 0.7, 0.01 * 1.0)
    return out


def hf_rms(t, x, a, b, width=5e-4):
    """RMS of x minus its moving average over `width` s, in [a, b]: the chattering."""
    m = window(t, a, b)
    y = x[m]
    n = max(3, int(round(width / (t[1] - t[0]))))
    kernel = np.ones(n) / n
    smooth = np.convolve(y, kernel, mode="same")
    core = slice(n, len(y) - n)
    return float(np.sqrt(np.mean((y[core] - smooth[core]) ** 2)))


def frf_from_step(t, s, h, f_max, df):
    """Frequency response of a linear system from its sampled unit-step response
    s(k h), k = 1.. (input stepped at t = 0): H = sum_k (s_k - s_{k-1}) e^{-j w k h},
    corrected by half a sample, on a uniform grid df..f_max (Hz). The record is zero
    padded; beyond it the response is held at its last value."""
    impulse = np.diff(np.concatenate(([0.0], s)))
    n = 1
    while n * h * df < 1.0:
        n *= 2
    spec = np.fft.rfft(impulse, n)
    freqs = np.fft.rfftfreq(n, h)
    # rfft uses e^{-j w k h} for k = 0..: sample k of `impulse` is at (k + 1) h
    keep = (freqs > 0) & (freqs <= f_max)
    f = freqs[keep]
    w = 2 * math.pi * f
    H = spec[keep] * np.exp(-1j * w * h) * np.exp(1j * w * h / 2)
    return f, H


def loop_margins(f, L):
    """Margins of a loop L(jw) given on a dense uniform frequency grid, with the phase
    unwrapped from the lowest frequency (a delay's phase keeps falling; python-control's
    stability_margins reports it wrapped). Returns gm (abs), pm (deg), w_gc, w_pc."""
    w = 2 * math.pi * f
    mag = np.abs(L)
    ph = np.degrees(np.unwrap(np.angle(L)))  # starts in (-180, 180]: -90 for an integrator
    gc = np.nonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))[0]
    pm = w_gc = math.nan
    if len(gc):
        i = gc[0]
        pm = float(180.0 + ph[i])
        w_gc = float(w[i])
    pc = np.nonzero((ph[:-1] > -180.0) & (ph[1:] <= -180.0))[0]
    gm = w_pc = math.inf
    if len(pc):
        i = pc[0]
        gm = float(1.0 / mag[i])
        w_pc = float(w[i])
    return {"gm": gm, "gm_db": 20 * math.log10(gm) if math.isfinite(gm) else math.inf,
            "pm": pm, "w_gc": w_gc, "w_pc": w_pc}
