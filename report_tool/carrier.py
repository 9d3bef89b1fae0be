"""The sampled current loop of the three-level model (docs/model.md section 2.2, "The
carrier limit"): why some carriers work and others do not.

The three-level model's controller samples at the carriers' peaks and valleys, every
T_s = 1 / (2 f_carrier), and the modulator holds its command for the half period; the leg
voltages' average over the half period is the command, and the currents are sampled where
their ripple crosses zero. Between samples the circuit is therefore the average circuit
(docs/model.md section 2.1) under a zero-order hold, exactly, and the loop is a discrete-time
linear system once the controller is linearised. This module builds that system with numpy:

- the average circuit in dq (line, VSC1, VSC2 currents, series capacitor voltage, DC-link
  energy) linearised at the closed loop's steady state, discretised with the hold
  (matrix exponential), the capacitor voltage measured as its mean over the interval that
  ended (the model's averaging ADC, an extra state);
- the controller of docs/model.md sections 3-4 sampled at t_k: the references (power
  feed-forward, DC PI, VSC2's capacitor-current estimate and active damping k_ad), the
  current law with the linear gain K on every channel (FT-C, ECN-C, DFT-C:
  u = R_hat i - c + v_t - K e; PI-C: u = v_t - c - Kp e - Ki x), the integrators advancing
  by forward Euler;
- optionally one sample of computation delay (the command computed at t_k applied from
  t_k+1, parameter `computation_delay`).

The loop is stable when every eigenvalue of its transition matrix lies inside the unit
circle; `spectral_radius` gives the largest magnitude, `stable_gains` the range of K for
which it is below 1. The nonlinear terms enter through their describing functions
(`effective_gain`): tanh(eps e) and sig^alpha(e) have large slopes at e = 0 and small ones
for large errors, so a loop whose K range is exceeded at small errors settles into a limit
cycle at the amplitude where the effective gain falls back to the boundary
(`limit_cycle_amplitude`), and diverges when no amplitude does.

Centralised mode (v_r measured, a constant here): the observer of the decentralised mode
is slower than the current loop by two orders of magnitude and is left out.
"""

import math

import numpy as np

F0 = 50.0
W = 2 * math.pi * F0
PLANT = {"R_sh1": 0.0165, "X_sh1": 0.165, "R_sh2": 0.0165, "X_sh2": 0.165, "R_line": 0.055,
         "X_line": 0.275, "X_dc": 0.55, "C_series": 3.3e-6}
NOMINAL = {"R_sh1": 0.015, "X_sh1": 0.15, "R_sh2": 0.015, "X_sh2": 0.15, "R_line": 0.05,
           "X_line": 0.25, "X_dc": 0.5, "C_series": 3e-6}
# The FMU's defaults (modelDescription.xml, docs/model.md Table 2, section 3)
GAINS = {"mu": 1.0, "rho": 1.0, "beta": 1.0, "alpha": 7 / 9, "eps": 30.0, "g_m": 0.1,
         "Kp1": 0.27, "Ki1": 6.13, "Kp2": 0.3, "Ki2": 6.56, "Kp_dc": 0.5, "Ki_dc": 10.0,
         "k_ad": 1.0, "v_dc_ref": 1.0}
# scenario 1's first segment (report_tool.experiments.OPERATING)
OPERATING = {"Vs_mag": 1.0, "Vs_angle": 0.0, "Vr_mag": 1.0, "Vr_angle": math.radians(5),
             "P_ref": 0.8, "Q_ref": -0.5, "Qsh1_ref": 0.0}
CONTROLLERS = {"FT-C": 1, "ECN-C": 2, "DFT-C": 3, "PI-C": 4}

# positions in the plant state
I, SH1, SH2, VC, WDC = 0, 2, 4, 6, 8
NX = 9


def elements(branch):
    """Inductances and capacitances (pu s) of a branch parameter set at 50 Hz."""
    return {"r_sh1": branch["R_sh1"], "l_sh1": branch["X_sh1"] / W,
            "r_sh2": branch["R_sh2"], "l_sh2": branch["X_sh2"] / W,
            "r_line": branch["R_line"], "l_line": branch["X_line"] / W,
            "c": branch["C_series"], "c_dc": 1.0 / (branch["X_dc"] * W)}


def resonances(branch=PLANT):
    """The circuit's two resonances in Hz: the line with the series capacitor (seen from
    node 2 with VSC2 open), and VSC2's own current path, L_sh2 in series with the series
    capacitor in parallel with the line (both buses stiff)."""
    e = elements(branch)
    f_line = 1 / (2 * math.pi * math.sqrt(e["l_line"] * e["c"]))
    l_par = e["l_sh2"] * e["l_line"] / (e["l_sh2"] + e["l_line"])
    f_vsc2 = 1 / (2 * math.pi * math.sqrt(l_par * e["c"]))
    return {"line_C": f_line, "L_sh2_C_line": f_vsc2}


def _j(v):
    return np.array([-v[1], v[0]])


def _power_current(p, q, v):
    k = (2 / 3) / (v @ v)
    return np.array([k * (p * v[0] + q * v[1]), k * (p * v[1] - q * v[0])])


def plant_rate(x, u, vs, vr, e, v_chopper=0.0):
    """d/dt of the average circuit (docs/model.md section 2.1) with converter voltages
    u = (u1_d, u1_q, u2_d, u2_q)."""
    i, i1, i2, vc = x[I:I + 2], x[SH1:SH1 + 2], x[SH2:SH2 + 2], x[VC:VC + 2]
    u1, u2 = u[0:2], u[2:4]
    v2 = vs - vc

    def ind(r, l, cur, v):
        return (v - r * cur - W * l * _j(cur)) / l

    d = np.empty(NX)
    d[I:I + 2] = ind(e["r_line"], e["l_line"], i, v2 - vr)
    d[SH1:SH1 + 2] = ind(e["r_sh1"], e["l_sh1"], i1, u1 - vs)
    d[SH2:SH2 + 2] = ind(e["r_sh2"], e["l_sh2"], i2, u2 - v2)
    d[VC:VC + 2] = ((i - i2) - W * e["c"] * _j(vc)) / e["c"]
    d[WDC] = -1.5 * (u1 @ i1 + u2 @ i2)
    return d


class Law:
    """A current law's linear part: `kind` "K" (FT-C, ECN-C, DFT-C: gain K on every
    channel, u = R_hat i - c + v_t - K e) or "PI" (PI-C with its gains)."""

    def __init__(self, kind="K", K=None, gains=None):
        self.g = dict(GAINS, **(gains or {}))
        self.kind = kind
        self.K = (self.g["mu"] + self.g["rho"] * self.g["g_m"] * self.g["eps"]) if K is None else K

    @property
    def n_integrators(self):
        return 5 if self.kind == "PI" else 1

    def control(self, xm, xi, vs, vr_u, setp, nom):
        """(u, rates of the integrators) of the sampled controller for measurements xm."""
        g = self.g
        i, i1, i2, vc = xm[I:I + 2], xm[SH1:SH1 + 2], xm[SH2:SH2 + 2], xm[VC:VC + 2]
        vdc = math.sqrt(max(2 * xm[WDC] / nom["c_dc"], 0.0))
        line = _power_current(setp["P_ref"], setp["Q_ref"], vr_u)
        ic_hat = W * nom["c"] * _j(vc)
        ref2 = line - ic_hat + g["k_ad"] * ((i - i2) - ic_hat)
        v2 = vs - vc
        p_ff = 1.5 * (v2 @ i2)
        along = vs / math.sqrt(vs @ vs)
        ref1 = (_power_current(-p_ff, setp["Qsh1_ref"], vs)
                - along * (g["Kp_dc"] * (g["v_dc_ref"] - vdc) + g["Ki_dc"] * xi[0]))
        e1, e2 = i1 - ref1, i2 - ref2
        c1 = -W * nom["l_sh1"] * _j(i1)
        c2 = -W * nom["l_sh2"] * _j(i2)
        if self.kind == "PI":
            u1 = vs - c1 - g["Kp1"] * e1 - g["Ki1"] * xi[1:3]
            u2 = v2 - c2 - g["Kp2"] * e2 - g["Ki2"] * xi[3:5]
            rates = np.concatenate([[g["v_dc_ref"] - vdc], e1, e2])
        else:
            u1 = nom["r_sh1"] * i1 - c1 + vs - self.K * e1
            u2 = nom["r_sh2"] * i2 - c2 + v2 - self.K * e2
            rates = np.array([g["v_dc_ref"] - vdc])
        return np.concatenate([u1, u2]), rates


def _inputs(op):
    vs = op["Vs_mag"] * np.array([math.cos(op["Vs_angle"]), math.sin(op["Vs_angle"])])
    vr = op["Vr_mag"] * np.array([math.cos(op["Vr_angle"]), math.sin(op["Vr_angle"])])
    return vs, vr


def _jacobian(f, x0, h=1e-7):
    f0 = f(x0)
    J = np.empty((len(f0), len(x0)))
    for k in range(len(x0)):
        dx = np.zeros(len(x0))
        dx[k] = h * max(1.0, abs(x0[k]))
        J[:, k] = (f(x0 + dx) - f(x0 - dx)) / (2 * dx[k])
    return J


def operating_point(law, plant=PLANT, nominal=NOMINAL, op=OPERATING):
    """The continuous closed loop's steady state (x, xi) for the law (Newton)."""
    e, nom = elements(plant), elements(nominal)
    vs, vr = _inputs(op)
    line = _power_current(op["P_ref"], op["Q_ref"], vr)
    x = np.zeros(NX)
    x[I:I + 2] = line
    x[SH2:SH2 + 2] = line
    x[SH1:SH1 + 2] = -line
    x[WDC] = 0.5 * e["c_dc"]
    z = np.concatenate([x, np.zeros(law.n_integrators)])

    def F(z):
        u, r = law.control(z[:NX], z[NX:], vs, vr, op, nom)
        return np.concatenate([plant_rate(z[:NX], u, vs, vr, e), r])

    for _ in range(50):
        res = F(z)
        step = np.linalg.solve(_jacobian(F, z), res)
        z = z - step
        if np.max(np.abs(step)) < 1e-12:
            break
    else:
        raise RuntimeError(f"the closed loop's steady state did not converge (residual {np.max(np.abs(res)):.3g})")
    return z[:NX], z[NX:]


def _expm(M):
    """Matrix exponential (scaling and squaring with a Pade 13 approximant via numpy)."""
    try:
        from scipy.linalg import expm

        return expm(M)
    except ImportError:  # pragma: no cover - scipy is in requirements.txt through pandapower
        n = max(0, int(math.ceil(math.log2(max(np.linalg.norm(M, 1), 1e-16)))) + 1)
        A = M / 2 ** n
        E, term = np.eye(len(M)), np.eye(len(M))
        for k in range(1, 20):
            term = term @ A / k
            E = E + term
        for _ in range(n):
            E = E @ E
        return E


def _key(d):
    return tuple(sorted(d.items()))


_CACHE = {}


def _cached(key, make):
    if key not in _CACHE:
        _CACHE[key] = make()
    return _CACHE[key]


def _linearisation(law, plant, nominal, op):
    """The plant's (A, B) and the sampled controller's Jacobians at the operating point of
    the law's default gains (the gain K moves the steady state by the steady error only, a
    few 1e-3 pu, so the linearisation stays that of the FMU's defaults while K is swept)."""
    e, nom = elements(plant), elements(nominal)
    vs, vr = _inputs(op)
    base = Law(law.kind, gains=law.g)
    x0, xi0 = _cached(("op", law.kind, _key(law.g), _key(plant), _key(nominal), _key(op)),
                      lambda: operating_point(base, plant, nominal, op))

    def plant_part():
        u0, _ = base.control(x0, xi0, vs, vr, op, nom)
        return (_jacobian(lambda x: plant_rate(x, u0, vs, vr, e), x0),
                _jacobian(lambda u: plant_rate(x0, u, vs, vr, e), u0))

    A, B = _cached(("AB", law.kind, _key(law.g), _key(plant), _key(nominal), _key(op)), plant_part)

    def controller_part(lw):
        return (_jacobian(lambda x: lw.control(x, xi0, vs, vr, op, nom)[0], x0),
                _jacobian(lambda xi: lw.control(x0, xi, vs, vr, op, nom)[0], xi0),
                _jacobian(lambda x: lw.control(x, xi0, vs, vr, op, nom)[1], x0),
                _jacobian(lambda xi: lw.control(x0, xi, vs, vr, op, nom)[1], xi0))

    key = (law.kind, _key(law.g), _key(plant), _key(nominal), _key(op))
    if law.kind == "PI":
        return (A, B) + _cached(("G",) + key, lambda: controller_part(law))
    # u is affine in K: its Jacobians at K = 0 and K = 1 give every K
    g0 = _cached(("G0",) + key, lambda: controller_part(Law("K", 0.0, law.g)))
    g1 = _cached(("G1",) + key, lambda: controller_part(Law("K", 1.0, law.g)))
    return (A, B) + tuple(a + law.K * (b - a) for a, b in zip(g0, g1))


def _hold(A, B, T):
    """The zero-order hold over T of [x; q], dq/dt = v_c, q(t_k) = 0: (Pxx, Gxu, Pqx, Gqu)
    with the q rows divided by T (the interval's mean of v_c)."""
    n = NX
    nu = B.shape[1]
    M = np.zeros((n + 2 + nu, n + 2 + nu))
    M[:n, :n] = A
    M[:n, n + 2:] = B
    M[n, VC] = M[n + 1, VC + 1] = 1.0
    E = _expm(M * T)
    return E[:n, :n], E[:n, n + 2:], E[n:n + 2, :n] / T, E[n:n + 2, n + 2:] / T


def transition_matrix(f_carrier, law, delay=False, plant=PLANT, nominal=NOMINAL, op=OPERATING):
    """The sampled closed loop's transition matrix over one sample T_s = 1/(2 f_carrier).

    State: the plant's deviation x_k at t_k, the capacitor voltage's mean over the interval
    that ended m_k, the integrators xi_k and, with `delay`, the command p_k computed at
    t_k-1 and applied over [t_k, t_k+1]."""
    T = 0.5 / f_carrier
    A, B, Gx, Gi, Rx, Ri = _linearisation(law, plant, nominal, op)
    n, nu = NX, 4
    Pxx, Gxu, Pqx, Gqu = _cached(("hold", T, A.tobytes(), B.tobytes()), lambda: _hold(A, B, T))
    ni = Gi.shape[1]
    # measurement: the plant's states with v_c replaced by its interval mean
    S = np.eye(n)
    S[VC, VC] = S[VC + 1, VC + 1] = 0.0
    Q = np.zeros((n, 2))
    Q[VC, 0] = Q[VC + 1, 1] = 1.0
    # u_k = Gx (S x_k + Q m_k) + Gi xi_k
    Ux = Gx @ S
    Um = Gx @ Q
    Ui = Gi
    nz = n + 2 + ni + (nu if delay else 0)
    Z = np.zeros((nz, nz))
    ix, im, ii = slice(0, n), slice(n, n + 2), slice(n + 2, n + 2 + ni)
    if delay:
        ip = slice(n + 2 + ni, nz)
        Z[ix, ix] = Pxx
        Z[ix, ip] = Gxu
        Z[im, ix] = Pqx
        Z[im, ip] = Gqu
        Z[ip, ix], Z[ip, im], Z[ip, ii] = Ux, Um, Ui
    else:
        Z[ix, ix] = Pxx + Gxu @ Ux
        Z[ix, im] = Gxu @ Um
        Z[ix, ii] = Gxu @ Ui
        Z[im, ix] = Pqx + Gqu @ Ux
        Z[im, im] = Gqu @ Um
        Z[im, ii] = Gqu @ Ui
    Z[ii, ix] = T * Rx @ S
    Z[ii, im] = T * Rx @ Q
    Z[ii, ii] = np.eye(ni) + T * Ri
    return Z


def spectral_radius(f_carrier, law, delay=False, **kw):
    """Largest eigenvalue magnitude of the sampled loop (< 1: stable)."""
    return float(np.max(np.abs(np.linalg.eigvals(transition_matrix(f_carrier, law, delay, **kw)))))


def dominant_mode(f_carrier, law, delay=False, **kw):
    """(|z|, frequency in Hz) of the eigenvalue of largest magnitude; the frequency is
    folded into [0, f_s/2] as a sampled signal shows it."""
    ev = np.linalg.eigvals(transition_matrix(f_carrier, law, delay, **kw))
    z = ev[np.argmax(np.abs(ev))]
    return float(abs(z)), float(abs(np.angle(z)) * 2 * f_carrier / (2 * math.pi))


def stable_gains(f_carrier, delay=False, gains=None, grid=None, **kw):
    """The linear gains K (on every channel of the K-laws) for which the sampled loop is
    stable: a list of (K_low, K_high) intervals over `grid` (default 0.01..100, log)."""
    grid = np.logspace(-2, 2, 81) if grid is None else np.asarray(grid)
    ok = [spectral_radius(f_carrier, Law("K", K, gains), delay, **kw) < 1 for K in grid]
    out, start, prev = [], None, None
    for K, s in zip(grid, ok):
        if s and start is None:
            start = K
        if not s and start is not None:
            out.append((float(start), float(prev)))
            start = None
        prev = K
    if start is not None:
        out.append((float(start), float(grid[-1])))
    return out


def largest_stable_gain(f_carrier, delay=False, gains=None, k_low=0.01, k_high=100.0, **kw):
    """The loop's high-gain limit: the largest K up to which every gain from k_low on is
    stable (0 if k_low is not; k_high if none up to it fails), to 0.1 %."""
    def stable(K):
        return spectral_radius(f_carrier, Law("K", K, gains), delay, **kw) < 1

    if not stable(k_low):
        return 0.0
    grid = np.logspace(math.log10(k_low), math.log10(k_high), 41)
    bad = next((K for K in grid[1:] if not stable(K)), None)
    if bad is None:
        return float(k_high)
    lo, hi = grid[np.searchsorted(grid, bad) - 1], bad
    while hi / lo > 1.001:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return float(lo)


def single_channel_limit(delay):
    """K T_s / L of a pure inductor under a sampled proportional law: 2 (pole 1 - K T_s/L
    at -1) without a delay, 1 with one sample (z^2 - z + K T_s / L = 0 on the unit circle)."""
    return 1.0 if delay else 2.0


def describing_gain(kind, A, gains=None):
    """The describing function of a channel's correction at error amplitude A (a sinusoid,
    the first harmonic of its output over A): mu + rho g_m N_tanh(A) (+ beta N_sig(A) for the
    finite-time laws). At A -> 0 it tends to mu + rho g_m eps (+ infinity with sig^alpha);
    for large A to mu."""
    g = dict(GAINS, **(gains or {}))
    th = np.linspace(0, 2 * math.pi, 721)[:-1]
    s = np.sin(th)
    x = A * s
    n_tanh = float(np.mean(np.tanh(g["eps"] * x) * s) * 2 / A)
    n = g["mu"] + g["rho"] * g["g_m"] * n_tanh
    if kind in ("FT-C", "DFT-C"):
        f = np.abs(x) ** g["alpha"] * np.sign(x)
        if kind == "DFT-C":  # the plain sign instead of tanh
            n = g["mu"] + g["rho"] * g["g_m"] * 4 / (math.pi * A)
        n += g["beta"] * float(np.mean(f * s) * 2 / A)
    return n


def limit_cycle_amplitude(kind, K_max, gains=None, a_max=2.0):
    """The error amplitude at which the law's describing gain falls to K_max (the sampled
    loop's high-gain limit): the predicted limit cycle. 0 if the law is stable at every
    amplitude, inf if not even a_max brings it below K_max (the predicted divergence)."""
    amps = np.logspace(-7, math.log10(a_max), 300)
    gain = np.array([describing_gain(kind, a, gains) for a in amps])
    if gain[0] <= K_max:
        return 0.0
    below = np.nonzero(gain <= K_max)[0]
    return float(amps[below[0]]) if len(below) else math.inf


def prediction(f_carriers, delays=(False, True)):
    """Per delay setting and carrier: the high-gain limit K_max, K_max T_s / L_sh2 (plant),
    the spectral radius and dominant mode of the K-laws' linear part (K = mu + rho g_m eps,
    ECN-C's small-signal gain) and of PI-C, and the predicted outcome per controller:
    "stable", "limit cycle A" (A the error amplitude at which the law's describing gain
    falls to K_max: FT-C and DFT-C always, ECN-C beyond its small-signal limit) or
    "unstable"."""
    l_sh = elements(PLANT)["l_sh2"]
    mu = GAINS["mu"]
    out = {}
    for delay in delays:
        rows = []
        for fc in f_carriers:
            T = 0.5 / fc
            kmax = largest_stable_gain(fc, delay)
            r_k, f_k = dominant_mode(fc, Law("K"), delay)
            r_pi, f_pi = dominant_mode(fc, Law("PI"), delay)
            r_mu = spectral_radius(fc, Law("K", mu), delay)
            verdict = {"PI-C": "stable" if r_pi < 1 else "unstable"}
            for name in ("FT-C", "ECN-C", "DFT-C"):
                if name == "ECN-C" and r_k < 1:
                    verdict[name] = "stable"
                    continue
                # beyond the small-signal limit (FT-C's and DFT-C's slope at e = 0 is
                # infinite): a limit cycle where the describing gain falls to K_max, if the
                # loop is stable at the gain the law falls to for large errors (mu)
                a = limit_cycle_amplitude(name, kmax) if r_mu < 1 else math.inf
                verdict[name] = f"limit cycle {a:.2g}" if math.isfinite(a) else "unstable"
            rows.append({"f_carrier": fc, "T_s": T, "K_max": kmax, "KT_L": kmax * T / l_sh,
                         "rho_K": r_k, "f_K": f_k, "rho_PI": r_pi, "f_PI": f_pi, "rho_mu": r_mu,
                         "verdict": verdict})
        out[delay] = rows
    return out


def stable_carriers(law, delay, f_low=1000.0, f_high=20000.0, n=121):
    """Carrier ranges (Hz) in which the law's linear part is stable, on a log grid of n."""
    fcs = np.logspace(math.log10(f_low), math.log10(f_high), n)
    ok = [spectral_radius(fc, law, delay) < 1 for fc in fcs]
    out, start, prev = [], None, None
    for fc, s in zip(fcs, ok):
        if s and start is None:
            start = fc
        if not s and start is not None:
            out.append((float(start), float(prev)))
            start = None
        prev = fc
    if start is not None:
        out.append((float(start), float(fcs[-1])))
    return out


if __name__ == "__main__":  # pragma: no cover - a quick look: python -m report_tool.carrier
    print("resonances [Hz]:", {k: round(v) for k, v in resonances().items()})
    fcs = [1000, 1500, 2000, 2500, 3000, 4000, 5000, 6000, 7000, 8000, 10000, 12000, 15000, 20000]
    for delay, rows in prediction(fcs).items():
        print(f"computation delay {delay}")
        for r in rows:
            print(f"  {r['f_carrier']:6.0f} Hz  K_max {r['K_max']:7.3g}  K_max Ts/L {r['KT_L']:5.2f}  "
                  f"K=4: |z| {r['rho_K']:.3f} at {r['f_K']:5.0f} Hz  PI: |z| {r['rho_PI']:.3f} at "
                  f"{r['f_PI']:5.0f} Hz  {r['verdict']}")
        for name, law in (("K = 4", Law("K")), ("K = mu = 1", Law("K", 1.0)), ("PI-C", Law("PI"))):
            print(f"  {name}: stable at", [(round(a), round(b)) for a, b in stable_carriers(law, delay)])
