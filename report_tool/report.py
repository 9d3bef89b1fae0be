"""Command line and orchestration of the reproduction report (python -m report_tool)."""

import argparse
import datetime
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import PROMISED_FILES
from . import claims as cl
from . import experiments as ex
from . import figures as fg
from . import scenario2 as sc2

REPO = Path(__file__).resolve().parents[1]
DEFAULT_FMU = REPO / "target" / "fmu" / "hpfc.fmu"
IEEE30_RUN = REPO / "examples" / "ieee30" / "run.py"


def fmt(x, d=3):
    if x is None:
        return "n/a"
    if isinstance(x, str):
        return x
    if not math.isfinite(x):
        return "inf" if x > 0 else ("-inf" if x < 0 else "nan")
    if x == 0:
        return "0"
    if abs(x) >= 1e4 or abs(x) < 1e-3:
        return f"{x:.{d - 1}e}"
    return f"{x:.{d}g}"


def ms(x):
    return "not settled" if not math.isfinite(x) else f"{x * 1e3:.3g} ms"


def md_table(header, rows):
    def cell(c):
        return str(c).replace("|", "\\|")
    out = ["| " + " | ".join(cell(h) for h in header) + " |",
           "|" + "|".join(["---"] + ["---:"] * (len(header) - 1)) + "|"]
    out += ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def with_ok(res):
    d = dict(res["data"] or {})
    d["_ok"] = res["ok"]
    d["_error"] = res["error"]
    return d


# ============================================================== experiments

def run_experiments(runner, cfg, fmu_path, out_dir, log):
    R = {"cfg": cfg}
    s1 = ex.scenario1_table(fmu_path)
    R["s1"] = s1

    res = runner.map("scenario 1 (8 runs)", "simulate", ex.scenario1_specs(s1))
    R["s1runs"] = {r["tag"][1:]: with_ok(r) for r in res}
    bad = [r["tag"] for r in res if not r["ok"]]
    if bad:
        log(f"report: scenario-1 runs failed: {bad}")

    res = runner.map("Fig. 6 fine runs", "simulate", ex.fine_specs(cfg, s1))
    R["fine"] = {r["tag"][1]: with_ok(r) for r in res}

    res = runner.map("Fig. 12 beta/alpha", "simulate", ex.settling_specs(cfg))
    R["settle_raw"] = res

    R["mc_plants"] = ex.mc_samples(cfg)
    res = runner.map("Monte Carlo", "simulate", ex.mc_specs(cfg, s1, R["mc_plants"]))
    R["mc_raw"] = res

    res = runner.map("Fig. 13 identification", "identify", ex.ident_specs(cfg))
    R["ident_raw"] = res
    res = runner.map("Fig. 13 time domain", "simulate", ex.delay_run_specs(cfg))
    R["delay_runs"] = {r["tag"][1:]: with_ok(r) for r in res}
    return R


def start_ieee30(cfg, fmu_path, out_dir, skip):
    """Start examples/ieee30/run.py (another engineer's pandapower master) if present."""
    if skip:
        return None, "skipped (--skip-ieee30)"
    if not IEEE30_RUN.is_file():
        return None, f"{IEEE30_RUN.relative_to(REPO)} does not exist"
    d = out_dir / "ieee30"
    d.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, str(IEEE30_RUN), "--fmu", str(fmu_path), "--out-dir", str(d),
           "--duration", f"{cfg.ieee30_duration:g}", "--no-progress"]
    f = open(d / "run.log", "w")
    proc = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, cwd=str(REPO))
    return (proc, f, cmd, time.perf_counter()), None


def finish_ieee30(handle, out_dir):
    proc, f, cmd, started = handle
    try:
        rc = proc.wait(timeout=900)
    except subprocess.TimeoutExpired:
        proc.kill()
        rc = "timeout"
    f.close()
    wall = time.perf_counter() - started
    d = out_dir / "ieee30"
    csv = d / "ieee30.csv"
    log = (d / "run.log").read_text(errors="replace")
    info = {"cmd": " ".join(Path(c).name if i == 1 else c for i, c in enumerate(cmd[1:], 1)),
            "rc": rc, "wall": wall, "log": log}
    if rc != 0 or not csv.is_file():
        info["error"] = f"examples/ieee30/run.py exited with {rc}"
        return None, info
    import pandas as pd

    return pd.read_csv(csv), info


# ============================================================== analysis

def analyse(R):
    A = {}
    s1, s1runs = R["s1"], R["s1runs"]
    # Tables 4 and 5 (the FMU's own integrals over metric_t_start..metric_t_end)
    A["table"] = {key: {m: float(r[m][-1]) for m in ex.MEASURES + ex.EFFORTS}
                  for key, r in s1runs.items() if r["_ok"]}
    A["steps"] = {key: ex.scenario_step_metrics(r, s1) for key, r in s1runs.items() if r["_ok"]}
    # bounds of Figs. 4-5
    b = {}
    for key, r in s1runs.items():
        if not r["_ok"]:
            continue
        t = r["time"]
        calm = np.ones(len(t), bool)  # outside the first 2 ms after each step
        for ts in (0.0, 0.1, 0.3, 0.5):
            calm &= ~((t > ts + ex.T_EPS) & (t < ts + 2e-3))
        mags = {"i_sh1": np.hypot(r["i_sh1d"], r["i_sh1q"]), "i_sh2": np.hypot(r["i_sh2d"], r["i_sh2q"]),
                "i": np.hypot(r["i_d"], r["i_q"]), "u1": np.hypot(r["u1_d"], r["u1_q"]),
                "u2": np.hypot(r["u2_d"], r["u2_q"])}
        b[key] = {k: float(np.max(v)) for k, v in mags.items()}
        b[key].update({f"{k}_calm": float(np.max(v[calm])) for k, v in mags.items()})
        b[key].update(vdc_min=float(np.min(r["v_dc"])), vdc_max=float(np.max(r["v_dc"])))
        ends = [x for x in (0.099, 0.299, 0.499, 0.7)]
        b[key]["vdc_steady"] = float(max(abs(np.interp(e, t, r["v_dc"]) - 1.0) for e in ends))
    A["bounds"] = b

    # Fig. 6 / Table 6: chattering
    fine = R["fine"]
    ch = {}
    for name, r in fine.items():
        if r["_ok"]:
            ch[name] = {s: ex.hf_rms(r["time"], r[s], 0.6, 0.7) for s in ("u2_d", "u1_d", "v_dc", "P_r")}
    A["chatter"] = ch

    # Fig. 7: observer
    dec = s1runs.get(("decentralised", "FT-C"))
    if dec is not None and dec["_ok"]:
        t = dec["time"]
        err = np.hypot(dec["vr_err_d"], dec["vr_err_q"])
        z_nom = math.hypot(ex.NOMINAL["R_line"], ex.NOMINAL["X_line"])
        bias = 0.1 * z_nom * np.hypot(dec["i_d"], dec["i_q"])
        obs = {"err": err, "bias": bias, "conv": {}, "steady": {}, "pred": {}}
        for t0, t1 in ((0.0, 0.1), (0.1, 0.3), (0.3, 0.5), (0.5, 0.7)):
            end = float(np.interp(t1 - 1e-3, t, err))
            obs["steady"][t0] = end
            obs["pred"][t0] = float(np.interp(t1 - 1e-3, t, bias))
            obs["conv"][t0] = ex.settle_after(t, err - end, t0, t1 - 1e-3, 0.1 * end + 1e-4)
        obs["peak_after_0"] = float(err[0])
        vr = np.hypot(*[np.interp(t, R["s1"]["time"], R["s1"]["Vr_mag"]) * f(
            np.interp(t, R["s1"]["time"], R["s1"]["Vr_angle"])) for f in (np.cos, np.sin)])
        obs["rel_steady_max"] = float(max(v / 1.0 for v in obs["steady"].values()))
        if "state.S_x11" in dec:
            Sx = np.array([[dec["state.S_x11"][-1], dec["state.S_x12"][-1]],
                           [dec["state.S_x21"][-1], dec["state.S_x22"][-1]]])
            St = np.array([[dec["state.S_th11"][-1], dec["state.S_th12"][-1]],
                           [dec["state.S_th21"][-1], dec["state.S_th22"][-1]]])
            obs["Sx_norm1"] = float(np.linalg.norm(Sx, 1))
            obs["Sth_norm1"] = float(np.linalg.norm(St, 1))
        del vr
        A["observer"] = obs

    # scenario 2: the fault from the two-bus network
    A["s2"] = sc2.analyse(R["s2"])

    # Fig. 12
    rows, example = [], None
    for res in R["settle_raw"]:
        _, sweep, beta, alpha, q = res["tag"]
        r = res["data"]
        if not res["ok"] or not len(r.get("time", [])):
            rows.append({"sweep": sweep, "beta": beta, "alpha": alpha, "e0": 2 / 3 * q,
                         "T_meas": math.nan, "T_bound": math.nan, "T_pred": math.nan,
                         "error": res["error"]})
            continue
        t = r["time"]
        k = int(np.argmin(np.abs(t - ex.T_STEP12)))
        e = r["i_sh1q"] - r["i_sh1_ref_q"]
        e0 = float(r["i_sh1q"][k] - r["i_sh1_ref_q"][k + 1])
        T_meas = ex.settle_after(t, e, ex.T_STEP12, t[-1], ex.SETTLE_FRACTION * abs(e0))
        V = r["V_lyapunov"]
        after = V[k + 1:]
        rise = float(np.max(np.diff(after))) if len(after) > 1 else 0.0
        rows.append({"sweep": sweep, "beta": beta, "alpha": alpha, "e0": abs(e0),
                     "T_meas": T_meas, "T_bound": ex.bound_T(e0, beta, alpha),
                     "T_pred": ex.threshold_T(e0, beta, alpha),
                     "residual": float(np.max(np.abs(e[-20:]))), "V0": float(V[k + 1]),
                     "V_rise": rise, "V_end": float(V[-1])})
        if sweep == "beta" and abs(beta - 1.0) < 1e-9 and example is None:
            example = (t, e, V)
        if sweep == "alpha" and abs(alpha - 0.5) < 1e-9 and example is None:
            example = (t, e, V)
    A["settle"] = rows
    A["settle_example"] = example

    # Monte Carlo
    mc = {name: {m: [] for m in ex.MEASURES} for name in ex.CONTROLLERS}
    failures = {name: 0 for name in ex.CONTROLLERS}
    by_sample = {}
    for res in R["mc_raw"]:
        _, i, name = res["tag"]
        if res["ok"]:
            for m in ex.MEASURES:
                mc[name][m].append(res["data"][m])
            by_sample.setdefault(i, {})[name] = res["data"]
        else:
            failures[name] += 1
            for m in ex.MEASURES:
                mc[name][m].append(math.nan)
    stats = {}
    for name in ex.CONTROLLERS:
        stats[name] = {}
        for m in ex.MEASURES:
            a = np.asarray(mc[name][m], dtype=float)
            a = a[np.isfinite(a)]
            stats[name][m] = {"median": float(np.median(a)) if len(a) else math.nan,
                              "p5": float(np.percentile(a, 5)) if len(a) else math.nan,
                              "p95": float(np.percentile(a, 95)) if len(a) else math.nan,
                              "max": float(np.max(a)) if len(a) else math.nan}
    wins = {}
    for m in ("MISE_P", "MISE_Q"):
        n = w = 0
        for i, d in by_sample.items():
            if all(c in d for c in ex.COMPARED):
                n += 1
                w += d["FT-C"][m] <= min(d["ECN-C"][m], d["PI-C"][m])
        wins[m] = (w, n)
    A["mc"] = {"values": mc, "stats": stats, "failures": failures, "wins": wins,
               "n": len(R["mc_plants"])}

    # Fig. 13
    A["bode"] = analyse_bode(R)
    dr = {}
    for key, r in R["delay_runs"].items():
        d = {"ok": r["_ok"], "error": r["_error"]}
        if len(r.get("time", [])):
            t = r["time"]
            m = ex.window(t, 0.3, 0.4)
            d["tail_dev"] = float(np.max(np.abs(r["P_r"][m] - 0.8))) if m.any() else math.nan
            d["peak_dev"] = float(np.max(np.abs(r["P_r"] - 0.8)))
            d["vdc_min"], d["vdc_max"] = float(np.min(r["v_dc"])), float(np.max(r["v_dc"]))
            d["t_end"] = float(t[-1])
        dr[key] = d
    A["delay"] = dr
    return A


def analyse_bode(R):
    import control

    cfg = R["cfg"]
    h = cfg.ident_h
    f_max = min(20e3, 0.2 / h)
    out = {"T": {}, "L": {}, "margins": {}, "pc": {}, "closed": {}, "vr": {}, "errors": []}
    for res in R["ident_raw"]:
        _, fam, k, inp, tau = res["tag"]
        if not res["ok"]:
            out["errors"].append((res["tag"], res["error"]))
            continue
        d = res["data"]
        if inp == "P_ref":
            f, T = ex.frf_from_step(d["time"], d["step"]["P_r"], h, f_max, df=0.2)
            out["T"][(fam, k)] = (f, T)
            L = T / (1.0 - T)
            out["L"][(fam, k)] = (f, L)
            w = 2 * math.pi * f
            for tau2 in [0.0] + list(cfg.delays):
                Ld = L * np.exp(-1j * w * tau2)
                mg = ex.loop_margins(f, Ld)
                Lfrd = control.frd(Ld, w)
                # python-control's margins on a 2000-point log subset (its search is slow on
                # the dense grid and the delay's phase is wrapped anyway)
                sub = np.unique(np.round(np.logspace(0, math.log10(len(w) - 1), 2000)).astype(int))
                gm, pm, sm, wpc, wgc, wms = control.stability_margins(control.frd(Ld[sub], w[sub]))
                out["pc"][(fam, k, tau2)] = {"gm": float(gm), "pm": float(pm),
                                             "wpc": float(wpc), "wgc": float(wgc)}
                closed = control.feedback(Lfrd, 1)
                Tc = np.asarray(closed.frequency_response(w).complex).reshape(-1)
                out["closed"][(fam, k, tau2)] = (f, Tc)
                out["margins"][(fam, k, tau2)] = mg
            m0 = out["margins"][(fam, k, 0.0)]
            m0["delay_margin"] = (math.radians(m0["pm"]) / m0["w_gc"]
                                  if math.isfinite(m0["pm"]) and m0["w_gc"] > 0 else math.nan)
        else:
            f, H = ex.frf_from_step(d["time"], d["step"]["P_r"], h, f_max, df=0.2)
            out["vr"][(fam, k, tau)] = (f, H)
            out.setdefault("vr_dc", {})[(fam, k, tau)] = float(d["step"]["P_r"][-1])
    return out


# ============================================================== verdicts

def verdicts(R, A, ieee):
    V = {}

    def put(cid, fn):
        try:
            V[cid] = fn()
        except Exception as exc:  # a missing run or figure: say so
            V[cid] = ("not available", f"could not be evaluated: {type(exc).__name__}: {exc}")

    T = A["table"]
    st = A["steps"]
    cen, dec = "centralised", "decentralised"

    def a1():
        res = []
        for mode in (cen, dec):
            r = R["s1runs"][(mode, "FT-C")]
            t = r["time"]
            eP = max(abs(np.interp(x, t, r["P_r"]) - ex.held(R["s1"], "P_ref", x)) for x in (0.299, 0.499, 0.7))
            eQ = max(abs(np.interp(x, t, r["Q_r"]) - ex.held(R["s1"], "Q_ref", x)) for x in (0.299, 0.499, 0.7))
            res.append((mode, eP, eQ))
        good = [m for m, eP, eQ in res if eP < 0.01 and eQ < 0.01]
        det = "; ".join(f"{m}: steady |P_r - P*| <= {fmt(p)}, |Q_r - Q*| <= {fmt(q)} pu at the ends "
                        "of the segments" for m, p, q in res)
        verdict = "reproduced" if len(good) == 2 else ("partly reproduced" if good else "not reproduced")
        return (verdict, det + "; criterion 0.01 pu (the decentralised offset is the observer's bias, A4)")
    put("A1", a1)

    def a2():
        s = A["mc"]["stats"]["FT-C"]
        n = A["mc"]["n"]
        p95P, p95Q = s["MIAE_P"]["p95"], s["MIAE_Q"]["p95"]
        fails = A["mc"]["failures"]["FT-C"]
        ok = p95P < 0.01 and p95Q < 0.01 and fails == 0
        return ("reproduced" if ok else "not reproduced",
                f"{n} plants uniform in +-10 %: FT-C's mean |e_P| (MIAE_P) 95th percentile {fmt(p95P)} pu, "
                f"MIAE_Q {fmt(p95Q)} pu (criterion < 1 % of 1 pu), MISE_P median {fmt(s['MISE_P']['median'])}, "
                f"max {fmt(s['MISE_P']['max'])}; failed runs {fails}")
    put("A2", a2)

    def a3():
        d = {n: st[(cen, n)] for n in ex.COMPARED}
        ok = all(math.isfinite(d[n]["recover_P_0.5"]) and d[n]["recover_P_0.5"] < 0.02 for n in ex.COMPARED)
        det = ", ".join(f"{n}: peak |dP_r| {fmt(d[n]['dev_P_0.5'])} pu, back within 0.01 pu after "
                        f"{ms(d[n]['recover_P_0.5'])}" for n in ex.COMPARED)
        return ("reproduced" if ok else "not reproduced", f"centralised, 10 deg angle step: {det}")
    put("A3", a3)

    def a4():
        o = A["observer"]
        conv = max(o["conv"].values())
        steady = max(o["steady"].values())
        pred = max(o["pred"].values())
        verdict = "reproduced" if steady < 0.005 and conv < 0.005 else (
            "partly reproduced" if conv < 0.005 else "not reproduced")
        return (verdict, f"the estimate converges within {ms(conv)} of every step, but keeps a steady "
                         f"error up to {fmt(steady)} pu ({fmt(100 * steady)} % of |v_r|), equal to the "
                         f"+10 % line-impedance mismatch times |i| ({fmt(pred)} pu predicted): the "
                         "observer uses nominal R, L")
    put("A4", a4)

    def a5():
        c, d = T[(cen, "FT-C")], T[(dec, "FT-C")]
        rP, rQ = d["MISE_P"] / c["MISE_P"], d["MISE_Q"] / c["MISE_Q"]
        rA = d["MIAE_P"] / c["MIAE_P"]
        best = all(d[m] <= min(T[(dec, n)][m] for n in ex.COMPARED) for m in ("MISE_P", "MISE_Q"))
        ok = rP <= 3 and rQ <= 3
        verdict = "reproduced" if ok and rA <= 3 else ("partly reproduced" if ok else "not reproduced")
        return (verdict, f"FT-C decentralised/centralised: MISE_P {fmt(d['MISE_P'])}/{fmt(c['MISE_P'])} "
                         f"= {rP:.2g}x, MISE_Q {rQ:.2g}x, MIAE_P {rA:.2g}x (the observer's bias); "
                         f"FT-C still lowest MISE decentralised: {best}")
    put("A5", a5)

    def a6():
        rows = [r for r in A["settle"] if math.isfinite(r.get("T_meas", math.nan))]
        worst = max(r["V_rise"] / r["V0"] for r in rows)
        endrel = max(r["V_end"] / r["V0"] for r in rows)
        ok = worst < 1e-3 and endrel < 0.05
        return ("reproduced" if ok else "partly reproduced",
                f"{len(rows)} nominal runs (mu = rho = 0): largest increase of V between samples "
                f"{fmt(worst)} of V(0), V(end)/V(0) <= {fmt(endrel)}; the discrete solver leaves a "
                "residual, not an exact zero")
    put("A6", a6)

    def a7():
        d = {n: st[(cen, n)] for n in ex.COMPARED}
        keys = ("settle_i_0.1", "settle_i_0.3")
        wins = sum(d["FT-C"][k] <= min(d["ECN-C"][k], d["PI-C"][k]) for k in keys)
        det = "; ".join(f"step at {k[-3:]} s: " + ", ".join(f"{n} {ms(d[n][k])}" for n in ex.COMPARED)
                        for k in keys)
        verdict = "reproduced" if wins == 2 else ("partly reproduced" if wins else "not reproduced")
        return (verdict, f"centralised, line-current error |i - i*| to 2 % of the jump: {det}")
    put("A7", a7)

    def s1():
        d = {n: st[(cen, n)] for n in ex.COMPARED}
        keys = [f"{a}_{s}_{t}" for a in ("settle", "over") for s in ("P", "Q") for t in (0.1, 0.3)]
        wins = [k for k in keys if d["FT-C"][k] <= min(d["ECN-C"][k], d["PI-C"][k]) + 1e-12]
        det = "; ".join(f"{k}: " + "/".join((ms(d[n][k]) if k.startswith("settle") else f"{d[n][k]:.2g} %")
                                            for n in ex.COMPARED) for k in keys)
        verdict = "reproduced" if len(wins) == len(keys) else (
            "partly reproduced" if len(wins) >= len(keys) / 2 else "not reproduced")
        return (verdict, f"centralised, FT-C/ECN-C/PI-C, 2 % band; FT-C best in {len(wins)} of "
                         f"{len(keys)}: {det}")
    put("S1", s1)

    def s2():
        d = {n: st[(cen, n)] for n in ex.COMPARED}
        ok = [k for k in ("dev_P_0.5", "dev_Q_0.5") if d["FT-C"][k] <= min(d["ECN-C"][k], d["PI-C"][k])]
        det = "; ".join(f"peak |{k[4]}_r - {k[4]}*|: " + "/".join(fmt(d[n][k]) for n in ex.COMPARED)
                        for k in ("dev_P_0.5", "dev_Q_0.5"))
        verdict = "reproduced" if len(ok) == 2 else ("partly reproduced" if ok else "not reproduced")
        return (verdict, f"angle step at 0.5 s with P*, Q* held (FT-C/ECN-C/PI-C, centralised): {det}")
    put("S2", s2)

    def s3():
        b = A["bounds"]
        keys = ("i_sh1", "i_sh2", "i", "u1", "u2")
        mx = {k: max(b[(m, n)][k] for m in ex.MODES for n in ex.COMPARED) for k in keys + tuple(k + "_calm" for k in keys)}

        def ok(sfx):
            return (mx["u1" + sfx] < 1.5 and mx["u2" + sfx] < 1.5
                    and max(mx["i_sh1" + sfx], mx["i_sh2" + sfx], mx["i" + sfx]) < 2.0)
        peak_u = {n: max(max(b[(m, n)]["u1"], b[(m, n)]["u2"]) for m in ex.MODES) for n in ex.COMPARED}
        verdict = "reproduced" if ok("") else ("partly reproduced" if ok("_calm") else "not reproduced")
        return (verdict,
                f"maxima over both modes and FT-C/ECN-C/PI-C: |i| {fmt(mx['i'])}, |i_sh1| {fmt(mx['i_sh1'])}, "
                f"|i_sh2| {fmt(mx['i_sh2'])} pu; |u1| {fmt(mx['u1'])}, |u2| {fmt(mx['u2'])} pu in spikes "
                "of under 1 ms at the steps (peak |u| " + ", ".join(f"{n} {fmt(v)}" for n, v in peak_u.items())
                + f"; the average model has no modulation limit, u_max = 0), |u1| {fmt(mx['u1_calm'])}, |u2| "
                f"{fmt(mx['u2_calm'])} pu outside the first 2 ms after each step (criterion: currents < 2 pu, "
                "voltages < 1.5 pu)")
    put("S3", s3)

    def s4():
        b = A["bounds"]
        rows = [(n, b[(cen, n)]) for n in ex.COMPARED]
        steady = max(x["vdc_steady"] for _, x in rows)
        lo = min(x["vdc_min"] for _, x in rows)
        hi = max(x["vdc_max"] for _, x in rows)
        verdict = "reproduced" if steady < 0.01 and lo > 0.9 and hi < 1.1 else (
            "partly reproduced" if steady < 0.01 else "not reproduced")
        det = ", ".join(f"{n} {fmt(x['vdc_min'])}..{fmt(x['vdc_max'])}" for n, x in rows)
        return (verdict, f"centralised: v_dc back within {fmt(steady)} pu of 1 at the end of every segment, "
                         f"but the transients span {det} pu (a {fmt(100 * (1 - lo))} % dip at the 0.1 s step; "
                         "criterion for 'reproduced': within +-10 %)")
    put("S4", s4)

    def lowest(measures):
        def f():
            parts, wins, total = [], 0, 0
            for mode in (cen, dec):
                for m in measures:
                    vals = {n: T[(mode, n)][m] for n in ex.COMPARED}
                    best = min(vals, key=vals.get)
                    total += 1
                    wins += best == "FT-C"
                    parts.append(f"{mode[:4]}. {m}: " + ", ".join(f"{n} {fmt(v)}" for n, v in vals.items()))
            verdict = "reproduced" if wins == total else ("partly reproduced" if wins else "not reproduced")
            return (verdict, f"FT-C lowest in {wins} of {total}; " + "; ".join(parts))
        return f
    put("S5", lowest(("MISE_P", "MISE_Q")))
    put("S6", lowest(("MIAE_P", "MIAE_Q")))
    put("S7", lowest(("MITAE_P", "MITAE_Q")))

    def s8():
        parts, ok = [], True
        for mode in (cen, dec):
            for m in ("MISE_P", "MISE_Q"):
                r = T[(mode, "PI-C")][m] / T[(mode, "FT-C")][m]
                parts.append(f"{mode[:4]}. {m} {r:.3g}x")
                if mode == cen:
                    ok &= 5 <= r <= 20
        return ("reproduced" if ok else "not reproduced",
                "PI-C/FT-C: " + ", ".join(parts) + " (criterion, centralised: 5x to 20x)")
    put("S8", s8)

    def s9():
        c = T[(cen, "FT-C")]
        d = T[(dec, "FT-C")]
        return ("not reproduced",
                f"FMU FT-C MISE_P {fmt(c['MISE_P'])} (centr.) / {fmt(d['MISE_P'])} (decentr.) against 2.06e-4, "
                f"MISE_Q {fmt(c['MISE_Q'])} / {fmt(d['MISE_Q'])} against 6.87e-4; docs/model.md section 9: the OCR "
                "table is garbled (e.g. its MIAE are below MITAE's scale) and its magnitudes are not "
                "reproducible from the published data - only the orderings are compared")
    put("S9", s9)

    def s10():
        spread = {}
        for e in ex.EFFORTS:
            v = [T[(cen, n)][e] for n in ex.COMPARED]
            spread[e] = (max(v) - min(v)) / max(abs(x) for x in v)
        worst = max(spread.values())
        return ("reproduced" if worst < 0.1 else "not reproduced",
                "centralised, (max - min)/max over FT-C/ECN-C/PI-C: " +
                ", ".join(f"{e[7:]} {100 * s:.2g} %" for e, s in spread.items()) + " (criterion < 10 %)")
    put("S10", s10)

    def s11():
        c = T[(cen, "FT-C")]
        paper = {"effort_u2_d": 1.018, "effort_u2_q": 0.201, "effort_u1_d": 0.995, "effort_u1_q": 0.068}
        rel = {e: c[e] / p for e, p in paper.items()}
        close = [e for e, r in rel.items() if abs(r - 1) < 0.15]
        verdict = "reproduced" if len(close) == 4 else ("partly reproduced" if close else "not reproduced")
        return (verdict, "FT-C centralised against the paper: " +
                ", ".join(f"{e[7:]} {fmt(c[e])} vs {p}" for e, p in paper.items()) +
                " (d axes within 15 %; the q-axis efforts depend on the operating point's reactive power)")
    put("S11", s11)

    def s12():
        c = A["chatter"]
        ru = c["DFT-C"]["u2_d"] / c["FT-C"]["u2_d"]
        rv = c["DFT-C"]["v_dc"] / c["FT-C"]["v_dc"]
        ok = ru > 10 and rv > 10
        return ("reproduced" if ok else "not reproduced",
                f"high-frequency RMS (signal minus its 0.5 ms mean, 0.6-0.7 s, sampled every "
                f"{fmt(R['cfg'].fine_interval * 1e6)} us): u2_d DFT-C {fmt(c['DFT-C']['u2_d'])} vs FT-C "
                f"{fmt(c['FT-C']['u2_d'])} pu ({ru:.3g}x), v_dc {fmt(c['DFT-C']['v_dc'])} vs "
                f"{fmt(c['FT-C']['v_dc'])} pu ({rv:.3g}x); criterion > 10x")
    put("S12", s12)

    def s13():
        parts, wins = [], 0
        for mode in (cen, dec):
            for m in ("MISE_P", "MISE_Q"):
                a, b = T[(mode, "DFT-C")][m], T[(mode, "FT-C")][m]
                wins += a > b
                parts.append(f"{mode[:4]}. {m} DFT-C {fmt(a)} vs FT-C {fmt(b)} ({a / b:.3g}x)")
        verdict = "reproduced" if wins == 4 else ("partly reproduced" if wins else "not reproduced")
        return (verdict, "; ".join(parts) + "; paper: 2.9x (P), 2.5x (Q)")
    put("S13", s13)

    def s14():
        o = A["observer"]
        conv = max(o["conv"].values())
        steady = max(o["steady"].values())
        verdict = "reproduced" if steady < 0.005 and conv < 0.005 else (
            "partly reproduced" if conv < 0.005 else "not reproduced")
        return (verdict, f"fast: the error settles within {ms(conv)} after each step (initial error "
                         f"{fmt(o['peak_after_0'])} pu from theta_hat(0) = (1, 0)); not precise: steady "
                         f"|error| {', '.join(fmt(v) for v in o['steady'].values())} pu per segment "
                         f"= 0.1 |Z_nom| |i| ({', '.join(fmt(v) for v in o['pred'].values())}); "
                         "criterion for 'precise' 0.005 pu")
    put("S14", s14)

    def s15():
        o = A["observer"]
        ok = all(abs(math.log10(o[k] / 1e-3)) < 0.5 for k in ("Sx_norm1", "Sth_norm1"))
        return ("reproduced" if ok else "not reproduced",
                f"FMU at 0.7 s: ||S_x||_1 = {fmt(o['Sx_norm1'])} (m/rho_x = 1e-4), ||S_th||_1 = "
                f"{fmt(o['Sth_norm1'])} (m |Lambda|^2 / rho_th) against 0.001")
    put("S15", s15)

    def m1():
        w = A["mc"]["wins"]
        (wp, n), (wq, _) = w["MISE_P"], w["MISE_Q"]
        s = A["mc"]["stats"]
        ok = n > 0 and wp / n >= 0.9 and wq / n >= 0.9
        part = n > 0 and (wp / n >= 0.9 or wq / n >= 0.9)
        return ("reproduced" if ok else ("partly reproduced" if part else "not reproduced"),
                f"FT-C lowest MISE_P in {wp} of {n} sampled plants, lowest MISE_Q in {wq} of {n}; "
                "median MISE_P " + ", ".join(f"{c} {fmt(s[c]['MISE_P']['median'])}" for c in ex.CONTROLLERS)
                + "; median MISE_Q " + ", ".join(f"{c} {fmt(s[c]['MISE_Q']['median'])}" for c in ex.CONTROLLERS)
                + " (criterion 90 %)")
    put("M1", m1)

    for cid, verdict in sc2.verdicts(A["s2"], R["s2_info"], fmt).items():
        V[cid] = verdict

    rows = [r for r in A["settle"] if math.isfinite(r.get("T_meas", math.nan))]

    def mono(sweep, key):
        def f():
            parts, okall = [], True
            for e0 in sorted({r["e0"] for r in rows if r["sweep"] == sweep}, reverse=True):
                sel = sorted((r for r in rows if r["sweep"] == sweep and r["e0"] == e0), key=lambda r: r[key])
                T_ = [r["T_meas"] for r in sel]
                inc = all(b > a for a, b in zip(T_, T_[1:]))
                dec_ = all(b < a for a, b in zip(T_, T_[1:]))
                okall &= dec_ if key == "beta" else inc
                parts.append(f"|e0| = {e0:.2g}: " + ", ".join(f"{key} {r[key]:g}: {r['T_meas'] * 1e3:.3g} ms"
                                                              for r in sel))
            return ("reproduced" if okall else "not reproduced", "measured: " + "; ".join(parts))
        return f
    put("G1", mono("beta", "beta"))
    put("G2", mono("alpha", "alpha"))

    def g3():
        h = ex.SOLVER_STEP
        within = [r for r in rows if r["T_meas"] <= r["T_bound"] + h]
        agree = [r for r in rows if abs(r["T_meas"] - r["T_pred"]) <= 0.1 * r["T_pred"] + 2 * h]
        worst = max(rows, key=lambda r: r["T_meas"] / r["T_bound"])
        verdict = "reproduced" if len(within) == len(rows) and len(agree) == len(rows) else (
            "partly reproduced" if len(within) == len(rows) else "not reproduced")
        return (verdict, f"{len(within)} of {len(rows)} runs settle (2 % of |e0|) within the bound "
                         f"T = L|e0|^(1-a)/(b(1-a)) + one solver step (largest ratio {worst['T_meas'] / worst['T_bound']:.3g} at "
                         f"beta {worst['beta']:g}, alpha {worst['alpha']:g}); {len(agree)} of {len(rows)} agree "
                         "with the closed loop's time to 2 % within 10 % + 2 solver steps")
    put("G3", g3)

    B = A["bode"]
    cfg = R["cfg"]

    def g4():
        parts, okd, ok0 = [], True, True
        for fam in ex.FAMILIES:
            for tau in [0.0] + list(cfg.delays):
                pms = [B["margins"][(fam, k, tau)]["pm"] for k in cfg.gains]
                dec_ = all(b < a for a, b in zip(pms, pms[1:]))
                if tau > 0:
                    okd &= dec_
                else:
                    ok0 &= dec_
                parts.append(f"{fam} {tau * 1e3:g} ms: " + "/".join(f"{p:.4g}" for p in pms))
        verdict = "reproduced" if okd else "not reproduced"
        return (verdict, "unwrapped phase margins in deg for K = " + "/".join(str(k) for k in cfg.gains)
                + ": " + "; ".join(parts) + f"; decreasing with K under a delay: {okd}, without delay: {ok0}")
    put("G4", g4)

    def g5():
        parts = []
        stable_fmu = []
        for fam in ex.FAMILIES:
            d = A["delay"][(fam, 100, 0.1)]
            stable = d["ok"] and d["tail_dev"] < 0.01
            stable_fmu.append(stable)
            parts.append(f"FMU {fam} x100, comm_delay 100 ms: " +
                         (f"stable, |P_r - P*| <= {fmt(d['tail_dev'])} pu over 0.3-0.4 s, v_dc "
                          f"{fmt(d['vdc_min'])}..{fmt(d['vdc_max'])}" if stable else
                          f"not stable ({d['error'] or 'error ' + fmt(d['tail_dev'])})"))
        for fam in ex.FAMILIES:
            m = B["margins"][(fam, 100, 0.1)]
            m1 = B["margins"][(fam, 1, min(cfg.delays))]
            dm = B["margins"][(fam, 1, 0.0)]["delay_margin"]
            parts.append(f"delay-in-the-loop model {fam}: K=100, 100 ms GM {m['gm_db']:.3g} dB, PM "
                         f"{m['pm']:.4g} deg (unstable) - but already K=1, {min(cfg.delays) * 1e3:g} ms: "
                         f"GM {m1['gm_db']:.3g} dB (delay margin at K=1 {dm * 1e3:.3g} ms)")
        verdict = "not reproduced" if all(stable_fmu) else "reproduced"
        return (verdict, "refuted by the time-domain runs: the FMU's delay acts on the communicated v_r "
                         "in the reference calculator (a feed-forward path), not inside the current loop; "
                         + "; ".join(parts))
    put("G5", g5)

    def h1():
        df, info = ieee
        if df is None:
            return ("not available", f"Fig. 15 not available: {info.get('error', 'no IEEE 30-bus run')}")
        m = df["time"] >= 0.1
        eP = float(np.max(np.abs(df["hpfc.P_12"][m] - df["P_ref"][m])) / abs(df["P_ref"].iloc[0]))
        eQ = float(np.max(np.abs(df["hpfc.Q_12"][m] - df["Q_ref"][m])))
        pl = df["plain.P_12"]
        ok = eP < 0.01 and eQ < 0.01
        return ("reproduced" if ok else "not reproduced",
                f"examples/ieee30, {df['time'].iloc[-1]:g} s of wind ({100 * df['wind_p'].min():.3g}.."
                f"{100 * df['wind_p'].max():.3g} MW): after 0.1 s max |P_r - P*| = {100 * eP:.2g} % of P*, "
                f"max |Q_r - Q*| = {fmt(eQ)} pu (criteria 1 %, 0.01 pu); without the HPFC the branch "
                f"carries {pl.min():.4g}..{pl.max():.4g} pu")
    put("H1", h1)
    return V


# ============================================================== figures and index

def make_figures(R, A, ieee, out):
    made, errors = [], {}

    def do(name, fn, *args):
        try:
            fn(out / name, *args)
            made.append(name)
        except Exception as exc:
            errors[name] = f"{type(exc).__name__}: {exc}"
            fg.placeholder(out / name, name, f"not available: {errors[name]}")

    s1runs, s1 = R["s1runs"], R["s1"]
    do("fig3_power.png", fg.fig3_power, s1runs, s1)
    do("fig4_currents.png", fg.fig4_currents, s1runs)
    do("fig5_voltages.png", fg.fig5_voltages, s1runs)
    do("fig6_chattering.png", fg.fig6_chattering, R["fine"], s1)
    do("fig7_observer.png", fg.fig7_observer, s1runs, s1, A.get("observer", {}).get("bias"))
    sc2.figures(out, R["s2"], do)
    do("fig12_settling.png", fg.fig12_settling, A["settle"], A["settle_example"])
    B = A["bode"]
    for fam, name in (("PI-C", "fig13_bode_pi.png"), ("ECN-C", "fig13_bode_ecn.png")):
        curves = {(k, tau): B["closed"][(fam, k, tau)] for (f_, k, tau) in B["closed"] if f_ == fam}
        do(name, fg.fig13_bode, fam, curves, R["cfg"].delays)
    do("fig13_fmu_delay.png", fg.fig13_fmu, B["vr"], R["delay_runs"], R["cfg"].gains, R["cfg"].delays)
    do("fig_monte_carlo.png", fg.fig_mc, A["mc"]["values"], A["mc"]["n"])
    df, info = ieee
    if df is not None:
        do("fig14_wind.png", fg.fig14_wind, df)
        do("fig15_ieee30.png", fg.fig15_ieee30, df)
    else:
        why = info.get("error", "not run")
        for name, title in (("fig14_wind.png", "Fig. 14"), ("fig15_ieee30.png", "Fig. 15")):
            fg.placeholder(out / name, f"{title}: not available", why)
            errors[name] = f"not available: {why}"
    return made, errors


def write_index(R, A, V, ieee, runner, out, args, walls, fig_errors, fmu_path):
    cfg = R["cfg"]
    T = A["table"]
    L = []
    w = L.append
    cmd = "scripts/report" + ("" if not args.argv else " " + " ".join(args.argv))
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True,
                                text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=REPO, capture_output=True,
                               text=True).stdout.strip()
        commit += " (work tree modified)" if dirty else ""
    except Exception:
        commit = "unknown"
    w("# Reproducing Shotorbani et al. (JOAPE 5(2), 2017) with the hpfc FMU\n")
    w(f"Generated {datetime.datetime.now().isoformat(timespec='seconds')} by `{cmd}` "
      f"({'reduced --quick mode: few sweep points, short IEEE 30-bus run' if cfg.quick else 'full mode'}). "
      f"FMU `{fmu_path}` (sha256 {runner.sha256[:16]}...), repository commit {commit}. "
      "Every number below comes from an FMU simulation driven by fmpy; the model is docs/model.md's "
      "average model with the plant at +10 % of nominal (the controllers use nominal values) unless "
      "a section says otherwise.\n")
    w("## Verdicts\n")
    w("One line per claim of the paper's abstract and section 4: reproduced, partly reproduced, "
      "not reproduced, or not available, with the numbers that decide.\n")
    for cid, src, text in cl.CLAIMS:
        verdict, detail = V[cid]
        w(cl.line(cid, verdict, f"{src}; {detail}"))
    counts = {v: sum(1 for x in V.values() if x[0] == v) for v in cl.VERDICTS}
    w("\nSummary: " + ", ".join(f"{n} {v}" for v, n in counts.items()) + ".\n")

    w("## Run\n")
    w(f"Dask: {runner.where} ({runner.n_workers} workers); every task is one complete "
      "`fmpy.simulate_fmu` run (or one finite-difference identification with FMU-state save/restore) "
      "inside a worker, which extracts the FMU once.\n")
    rows = [[s.name, s.runs, s.failed, f"{s.wall:.1f}", f"{s.rate:.2f}"] for s in runner.sweeps]
    w(md_table(["sweep", "runs", "failed", "wall time [s]", "runs/s"], rows))
    w("")
    w("Wall times of the phases: " + ", ".join(f"{k} {v:.1f} s" for k, v in walls.items()) + ".\n")
    if fig_errors:
        w("Figures that could not be drawn: " + "; ".join(f"{k}: {v}" for k, v in fig_errors.items()) + "\n")

    w("## Scenario 1 (paper 4.1): Figs. 3-5, Tables 4-6\n")
    w("Scenario 1 with the FMU's bundled input table (P* 0.8 -> 1.2 -> 1.0, Q* -0.5 -> -0.8 -> 0 at "
      "0.1 s and 0.3 s, load angle +5 -> -5 deg at 0.5 s), communication step 1e-4 s.\n")
    w("![Fig. 3](fig3_power.png)\n\n![Fig. 4](fig4_currents.png)\n\n![Fig. 5](fig5_voltages.png)\n")
    w("**Table 4** - tracking measures over 0.3-0.7 s (the FMU's outputs MISE_P ... MITAE_Q, Eq. 32), "
      "and **Table 6** (DFT-C rows):\n")
    rows = []
    for mode in ex.MODES:
        for n in ex.CONTROLLERS:
            if (mode, n) in T:
                rows.append([f"{mode}", n] + [fmt(T[(mode, n)][m]) for m in ex.MEASURES])
    rows.append(["paper (OCR)", "FT-C", "2.062e-4", "4.900e-3", "5.059e-4", "6.868e-4", "7.100e-3", "1.200e-3"])
    rows.append(["paper (OCR)", "ECN-C", "2.315e-4", "1.600e-3", "2.062e-4", "8.481e-4", "1.130e-3", "2.000e-3"])
    rows.append(["paper (OCR)", "PI-C", "3.400e-3", "1.950e-3", "1.600e-3", "7.400e-3", "2.570e-3", "2.800e-3"])
    rows.append(["paper (OCR)", "DFT-C", "6.005e-4", "4.500e-3", "5.552e-4", "1.700e-3", "1.070e-2", "1.400e-3"])
    w(md_table(["mode", "controller"] + list(ex.MEASURES), rows))
    w("\n**Table 5** - control effort (1/t_d) int u^2 dt per converter voltage channel:\n")
    rows = []
    for mode in ex.MODES:
        for n in ex.CONTROLLERS:
            if (mode, n) in T:
                rows.append([mode, n] + [fmt(T[(mode, n)][e], 4) for e in ex.EFFORTS])
    rows.append(["paper (OCR)", "FT-C", "0.995", "0.068", "1.018", "0.201"])
    rows.append(["paper (OCR)", "ECN-C", "0.994", "0.067", "1.022", "0.201"])
    rows.append(["paper (OCR)", "PI-C", "0.993", "0.067", "1.024", "0.200"])
    w(md_table(["mode", "controller"] + list(ex.EFFORTS), rows))
    w("\nStep response of scenario 1 (centralised): settling to 2 % of the step and overshoot in % "
      "of the step; line-current error settling; deviation at the angle step:\n")
    rows = []
    for n in ex.CONTROLLERS:
        s = A["steps"].get(("centralised", n))
        if s:
            rows.append([n] + [ms(s[f"settle_{x}_{t}"]) for t in (0.1, 0.3) for x in ("P", "Q", "i")]
                        + [f"{s[f'over_{x}_{t}']:.2g}" for t in (0.1, 0.3) for x in ("P", "Q")]
                        + [fmt(s["dev_P_0.5"]), fmt(s["dev_Q_0.5"])])
    w(md_table(["controller", "t_s P @0.1", "t_s Q @0.1", "t_s i @0.1", "t_s P @0.3", "t_s Q @0.3",
                "t_s i @0.3", "OS P @0.1 %", "OS Q @0.1 %", "OS P @0.3 %", "OS Q @0.3 %",
                "peak dP @0.5", "peak dQ @0.5"], rows))
    w("\n### Fig. 6 - chattering of the discontinuous FT-C\n")
    w(f"FT-C and DFT-C, centralised, sampled every {cfg.fine_interval * 1e6:g} us. DFT-C applies "
      "sign(e), sampled once per 5 us solver step (docs/model.md section 4; the FMU's README). The chattering "
      "measure is the RMS of the signal minus its 0.5 ms moving average over 0.6-0.7 s.\n")
    ch = A["chatter"]
    if ch:
        rows = [[n] + [fmt(ch[n][s]) for s in ("u2_d", "u1_d", "v_dc", "P_r")] for n in ch]
        w(md_table(["controller", "HF RMS u2_d", "HF RMS u1_d", "HF RMS v_dc", "HF RMS P_r"], rows))
    w("\n![Fig. 6](fig6_chattering.png)\n")

    w("### Fig. 7 - the adaptive observer (decentralised mode)\n")
    w("The observer (Eqs. 29-31, Table 3 gains) estimates v_r from the local line current and v_2, "
      "with the nominal line R, L. The plant's line is 10 % larger, so the estimate carries a steady "
      "error of 0.1 (R_nom + j X_nom) i - panel (c) shows the prediction. The tracking with the "
      "observer (no communication) is compared with the centralised run (v_r measured).\n")
    o = A.get("observer")
    if o:
        rows = [[f"{t0:g}-{t1:g} s", ms(o["conv"][t0]), fmt(o["steady"][t0]), fmt(o["pred"][t0])]
                for t0, t1 in ((0.0, 0.1), (0.1, 0.3), (0.3, 0.5), (0.5, 0.7))]
        w(md_table(["segment", "error settles within", "steady |error| [pu]", "0.1 |Z_nom| |i| [pu]"], rows))
        w(f"\nObserver matrices at 0.7 s: ||S_x||_1 = {fmt(o.get('Sx_norm1'))}, ||S_th||_1 = "
          f"{fmt(o.get('Sth_norm1'))} (the paper: 0.001).\n")
    w("![Fig. 7](fig7_observer.png)\n")

    sc2.index_section(w, A["s2"], R["s2_info"], R["s2"], fmt, md_table)

    w("## Fig. 12 - settling time against beta and alpha (paper 4.3)\n")
    w("A clean one-channel experiment: nominal plant (plant.* = nominal.*), FT-C with mu = rho = 0, "
      "centralised; at t = 1 ms the VSC1 reactive-power reference Qsh1_ref steps, which steps the "
      "q-current reference of VSC1 by (2/3) Qsh1_ref / v_sd and nothing else. Its error then obeys "
      "L_hat de/dt = -beta sig^alpha(e) exactly, which reaches 0 at T = L_hat |e0|^(1-alpha) / "
      "(beta (1-alpha)) (docs/model.md section 4, L_hat = X_sh / (2 pi 50)). The FMU's settling time is "
      "measured on every 5 us solver step as the time after which |e| stays below 2 % of |e0|; the "
      "same closed loop needs L_hat (|e0|^(1-a) - (0.02|e0|)^(1-a)) / (beta (1-a)) for that "
      "(dotted), which is below the bound by the factor 1 - 0.02^(1-alpha). The discretised "
      "controller does not reach an exact zero: it ends in a residual of about "
      "(beta h / (2 L_hat))^(1/(1-alpha)), which is why beta stops at 5 (at beta = 10 the residual "
      "approaches the 2 % band).\n")
    rows = [[r["sweep"], f"{r['beta']:g}", f"{r['alpha']:g}", f"{r['e0']:.3g}",
             ms(r["T_meas"]), ms(r["T_pred"]), ms(r["T_bound"]), fmt(r.get("residual"))]
            for r in A["settle"]]
    w(md_table(["sweep", "beta", "alpha", "|e0| [pu]", "measured", "closed loop to 2 %", "bound T",
                "final |e|"], rows))
    w("\n![Fig. 12](fig12_settling.png)\n")

    w("## Fig. 13 - control gain and communication delay (paper 4.3)\n")
    w("**Interpretation.** The OCR loses the symbol of the paper's gain K. Here K multiplies the "
      "feedback gains of the current regulator: PI-C with Kp1, Ki1, Kp2, Ki2 times K, and ECN-C with "
      "mu = K (its linear gain; rho g_m eps = 3 is kept). FT-C's sig^alpha term has an infinite "
      "small-signal gain at e = 0 and so no linearisation to draw a Bode diagram of; DFT-C neither.\n")
    w("**Linearisation.** From the FMU's steady state (scenario 1's t = 0 point, centralised), saved "
      "with fmi2GetFMUstate, P_ref is stepped by +1e-3 and (after restoring the state) by -1e-3 "
      f"pu; P_r is sampled every {cfg.ident_h * 1e6:g} us for {cfg.ident_record:g} s. The central "
      "difference is the step response of the linearised closed loop T(s) = P_r/P_ref (through the "
      "reference calculator and the current loop); its frequency response is the z-transform of the "
      "differenced samples (zero padded to a 0.2 Hz grid) and becomes a python-control FRD model. "
      "The equivalent unity-feedback loop is L = T / (1 - T).\n")
    w("**Where the delay goes.** The paper delays the remote measurement. In the FMU (and in the "
      "paper's Fig. 2) that measurement is v_r, which enters only the reference calculator (Eq. 6): a "
      "feed-forward path. A delay there cannot destabilise anything - the right panel of the last "
      "figure shows the time-domain runs with comm_delay = 100 ms and K = 100. The paper's Bode "
      "diagram is only meaningful with the delay inside the loop, so Figs. 13 (PI-C, ECN-C) show "
      "the closed loop L e^(-s tau) / (1 + L e^(-s tau)) built from the identified L, and the margins "
      "are those of L e^(-s tau), with the phase unwrapped from low frequency. python-control's "
      "`stability_margins` on the same FRD data reports the wrapped phase, listed for comparison.\n")
    B = A["bode"]
    rows = []
    for fam in ex.FAMILIES:
        for k in cfg.gains:
            for tau in [0.0] + list(cfg.delays):
                m = B["margins"].get((fam, k, tau))
                p = B["pc"].get((fam, k, tau))
                if not m:
                    continue
                stable = (m["gm"] > 1 and m["pm"] > 0)
                extra = (f"{m['delay_margin'] * 1e3:.3g} ms" if tau == 0 and math.isfinite(m.get("delay_margin", math.nan))
                         else "")
                rows.append([fam, k, f"{tau * 1e3:g}", fmt(m["gm_db"]), f"{m['pm']:.4g}",
                             fmt(m["w_gc"] / (2 * math.pi)), fmt(m["w_pc"] / (2 * math.pi)),
                             "stable" if stable else "unstable", extra,
                             f"{fmt(20 * math.log10(p['gm']) if p['gm'] > 0 and math.isfinite(p['gm']) else p['gm'])} / {p['pm']:.4g}"])
    w(md_table(["regulator", "K", "delay [ms]", "GM [dB]", "PM [deg]", "gain crossover [Hz]",
                "phase crossover [Hz]", "Nyquist", "delay margin", "python-control GM dB / PM (wrapped)"], rows))
    w("")
    for line_ in margin_lines(A, cfg):
        w(line_)
    w("\n![Fig. 13 PI-C](fig13_bode_pi.png)\n\n![Fig. 13 ECN-C](fig13_bode_ecn.png)\n\n"
      "![Fig. 13 FMU delay](fig13_fmu_delay.png)\n")
    rows = []
    for (fam, k, tau), d in A["delay"].items():
        rows.append([fam, k, f"{tau * 1e3:g}", "ok" if d["ok"] else f"FMU error: {d['error']}",
                     fmt(d.get("peak_dev")), fmt(d.get("tail_dev")),
                     f"{fmt(d.get('vdc_min'))}..{fmt(d.get('vdc_max'))}"])
    w("Time-domain runs in the FMU (centralised, comm_delay, load-angle step +5 -> -5 deg at "
      f"{ex.DELTA_STEP_AT:g} s, P* = 0.8, Q* = -0.5):\n")
    w(md_table(["regulator", "K", "comm_delay [ms]", "run", "peak |P_r - P*|", "|P_r - P*| 0.3-0.4 s",
                "v_dc range"], rows))

    w("\n## Monte Carlo: +-10 % parameter uncertainty\n")
    mc = A["mc"]
    w(f"{mc['n']} plants, each plant.* parameter (R_sh1, X_sh1, R_sh2, X_sh2, R_line, X_line, X_dc, "
      f"C_series) drawn uniformly within +-10 % of nominal (seed {cfg.seed}); the same plants for all "
      f"four controllers ({4 * mc['n']} runs), scenario 1, centralised, controllers on nominal "
      "values. Failed runs: " + ", ".join(f"{k} {v}" for k, v in mc["failures"].items()) + ".\n")
    rows = []
    for n in ex.CONTROLLERS:
        s = mc["stats"][n]
        rows.append([n] + [f"{fmt(s[m]['median'])} [{fmt(s[m]['p5'])}, {fmt(s[m]['p95'])}]"
                           for m in ("MISE_P", "MISE_Q", "MIAE_P", "MIAE_Q")])
    w(md_table(["controller", "MISE_P median [5 %, 95 %]", "MISE_Q", "MIAE_P", "MIAE_Q"], rows))
    w("\n![Monte Carlo](fig_monte_carlo.png)\n")

    w("## Figs. 14-15 - IEEE 30-bus grid with a wind farm (paper 4.4)\n")
    df, info = ieee
    if df is None:
        w(f"**Not available**: {info.get('error')}. Figures 14 and 15 are placeholders.\n")
    else:
        w(f"Run by the report: `{info['cmd']}` ({info['wall']:.1f} s; examples/ieee30/README.md "
          "describes the pandapower master, the synthetic wind profile and the coupling). Its output "
          "is in `ieee30/`.\n")
        summary = [x for x in info["log"].splitlines() if x.startswith("  ") or x.startswith("IEEE")]
        if summary:
            w("```\n" + "\n".join(summary) + "\n```\n")
    w("![Fig. 14](fig14_wind.png)\n\n![Fig. 15](fig15_ieee30.png)\n")
    (out / "index.md").write_text("\n".join(L) + "\n")


def margin_lines(A, cfg):
    B = A["bode"]
    out = []
    for fam in ex.FAMILIES:
        m0 = [B["margins"][(fam, k, 0.0)] for k in cfg.gains]
        out.append(f"- {fam}: without delay the loop crosses 0 dB at " +
                   ", ".join(f"{m['w_gc'] / (2 * math.pi):.4g} Hz (PM {m['pm']:.3g} deg)" for m in m0) +
                   f" for K = {', '.join(str(k) for k in cfg.gains)}; it tolerates a delay of at most " +
                   ", ".join(f"{m['delay_margin'] * 1e3:.3g} ms" for m in m0) + " in the loop.")
    return out


def to_json(x):
    if isinstance(x, dict):
        return {(k if isinstance(k, str) else "|".join(map(str, k)) if isinstance(k, tuple) else str(k)): to_json(v)
                for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_json(v) for v in x]
    if isinstance(x, np.ndarray):
        return None
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else str(float(x))
    if isinstance(x, (np.integer,)):
        return int(x)
    return x


def main(argv=None):
    ap = argparse.ArgumentParser(prog="scripts/report", description=__doc__)
    ap.add_argument("--out", type=Path, default=REPO / "report", help="output directory (default <repo>/report)")
    ap.add_argument("--quick", action="store_true", help="reduced mode: few sweep points, 8 Monte Carlo runs, "
                                                          "short IEEE 30-bus run (about a minute)")
    ap.add_argument("--scheduler", default=None, help="address of a running Dask scheduler, e.g. "
                                                      "tcp://host:8786 (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, default=None, help="LocalCluster worker processes (default: CPU count, "
                                                             "at most 8)")
    ap.add_argument("--fmu", type=Path, default=Path(os.environ.get("HPFC_FMU") or DEFAULT_FMU))
    ap.add_argument("--mc-samples", type=int, default=None,
                    help="Monte Carlo plants (x 4 controllers; default 250 = 1000 runs, --quick 2 = 8 runs)")
    ap.add_argument("--seed", type=int, default=2017)
    ap.add_argument("--skip-ieee30", action="store_true", help="do not run examples/ieee30")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    started = time.perf_counter()

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    fmu_path = args.fmu.resolve()
    if not fmu_path.is_file():
        ap.error(f"{fmu_path} not found; build it with `cargo build --release`")
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    for name in PROMISED_FILES:
        (out / name).unlink(missing_ok=True)
    cfg = ex.Config(args.quick, args.mc_samples, args.seed)
    workers = args.workers or min(8, os.cpu_count() or 2)

    from .cluster import Runner

    walls = {}
    t0 = time.perf_counter()
    ieee_handle, ieee_why = start_ieee30(cfg, fmu_path, out, args.skip_ieee30)
    cache = os.environ.get("REPORT_RAW_CACHE")  # development aid: reuse the simulations
    if cache and Path(cache).is_file():
        import pickle

        R, runner = pickle.loads(Path(cache).read_bytes())
        log(f"report: simulations loaded from {cache}")
    else:
        runner = Runner(fmu_path, scheduler=args.scheduler, workers=workers,
                        progress=not args.no_progress)
        walls["cluster start"] = time.perf_counter() - t0
        log(f"report: {runner.where}, {runner.n_workers} workers; FMU {fmu_path}")
        try:
            t0 = time.perf_counter()
            R = run_experiments(runner, cfg, fmu_path, out, log)
            walls["simulations"] = time.perf_counter() - t0
        finally:
            runner.close()
        t0 = time.perf_counter()
        R["s2"], R["s2_info"] = sc2.run_all(cfg, fmu_path, log)
        walls["scenario 2 (client process)"] = time.perf_counter() - t0
        if cache:
            import pickle

            saved = runner.client, runner.cluster, runner.data, runner.functions
            runner.client = runner.cluster = runner.data = runner.functions = None
            Path(cache).write_bytes(pickle.dumps((R, runner)))
            runner.client, runner.cluster, runner.data, runner.functions = saved
    t0 = time.perf_counter()
    if ieee_handle is not None:
        log("report: waiting for examples/ieee30/run.py")
        ieee = finish_ieee30(ieee_handle, out)
        walls["IEEE 30-bus run (started first, in parallel, until collected)"] = ieee[1]["wall"]
    else:
        ieee = (None, {"error": ieee_why})
    t0 = time.perf_counter()
    A = analyse(R)
    V = verdicts(R, A, ieee)
    walls["analysis"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    made, fig_errors = make_figures(R, A, ieee, out)
    walls["figures"] = time.perf_counter() - t0
    walls["total"] = time.perf_counter() - started
    write_index(R, A, V, ieee, runner, out, args, walls, fig_errors, fmu_path)
    (out / "claims.json").write_text(json.dumps(
        [{"id": cid, "source": src, "claim": text, "verdict": V[cid][0], "detail": V[cid][1]}
         for cid, src, text in cl.CLAIMS], indent=1))
    summary = {"tables": A["table"], "steps": A["steps"], "bounds": A["bounds"], "chatter": A["chatter"],
               "scenario2": A["s2"], "settle": A["settle"], "mc_stats": A["mc"]["stats"],
               "mc_wins": A["mc"]["wins"], "margins": A["bode"]["margins"], "delay_runs": A["delay"],
               "sweeps": [{"name": s.name, "runs": s.runs, "failed": s.failed, "wall_s": s.wall,
                           "runs_per_s": s.rate} for s in runner.sweeps],
               "walls_s": walls, "quick": cfg.quick, "scheduler": runner.where}
    (out / "results.json").write_text(json.dumps(to_json(summary), indent=1))
    for cid, _, _ in cl.CLAIMS:
        log(cl.line(cid, *V[cid]))
    log(f"report: wrote {out / 'index.md'} and {len(made)} figures in {walls['total']:.1f} s")
    missing = [n for n in PROMISED_FILES if not (out / n).is_file()]
    if missing:
        log(f"report: missing {missing}")
        return 1
    return 0
