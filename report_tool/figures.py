"""The report's figures (matplotlib, Agg). Each function writes one PNG."""

import math

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402,F401

from . import experiments as ex  # noqa: E402

COLORS = {"FT-C": "tab:blue", "ECN-C": "tab:orange", "DFT-C": "tab:red", "PI-C": "tab:green"}
DPI = 100


def _finish(fig, path, title=None):
    if title:
        fig.suptitle(title, fontsize=13)
    fig.tight_layout(rect=(0, 0, 1, 0.96) if title else None)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _grid(ax):
    ax.grid(True, alpha=0.3)


def placeholder(path, title, text):
    fig, ax = plt.subplots(figsize=(8, 3))
    ax.axis("off")
    ax.text(0.5, 0.6, title, ha="center", va="center", fontsize=14)
    ax.text(0.5, 0.35, text, ha="center", va="center", fontsize=10, wrap=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig3_power(path, s1runs, s1):
    fig, axes = plt.subplots(3, 2, figsize=(13, 11))
    for col, mode in enumerate(ex.MODES):
        t = s1runs[(mode, "FT-C")]["time"]
        for row, (sig, label) in enumerate((("P_r", "P_r [pu]"), ("Q_r", "Q_r [pu]"),
                                            ("P_r", "P_r [pu]"))):
            ax = axes[row, col]
            ref = ex.held(s1, "P_ref" if sig == "P_r" else "Q_ref", t)
            ax.plot(t, ref, "k--", lw=1.1, label="reference", drawstyle="steps-post")
            for name in ex.COMPARED:
                r = s1runs[(mode, name)]
                ax.plot(r["time"], r[sig], color=COLORS[name], lw=1.1, label=name)
            ax.set_ylabel(label)
            ax.set_xlabel("time [s]")
            _grid(ax)
            if row == 2:
                ax.set_xlim(0.099, 0.118)
                m = ex.window(t, 0.099, 0.118)
                lo = min(s1runs[(mode, n)]["P_r"][m].min() for n in ex.COMPARED)
                hi = max(s1runs[(mode, n)]["P_r"][m].max() for n in ex.COMPARED)
                ax.set_ylim(lo - 0.03 * (hi - lo), hi + 0.03 * (hi - lo))
                ax.set_title(f"{mode}: P_r, zoom on the step at 0.1 s")
            else:
                ax.set_title(f"{mode}: {'active' if sig == 'P_r' else 'reactive'} power at bus r")
        axes[0, col].legend(loc="lower right", fontsize=9)
    _finish(fig, path, "Fig. 3 - scenario 1, power flow at the receiving end (+10 % plant mismatch)")


def fig4_currents(path, s1runs, mode="centralised"):
    fig, axes = plt.subplots(2, 2, figsize=(13, 8))
    for ax, sig, title in zip(axes.flat, ("i_sh1d", "i_sh1q", "i_sh2d", "i_sh2q"),
                              ("(a) VSC1 d-axis current", "(b) VSC1 q-axis current",
                               "(c) VSC2 d-axis current", "(d) VSC2 q-axis current")):
        for name in ex.COMPARED:
            r = s1runs[(mode, name)]
            ax.plot(r["time"], r[sig], color=COLORS[name], lw=1.0, label=name)
        ax.set_title(title)
        ax.set_ylabel(f"{sig} [pu]")
        ax.set_xlabel("time [s]")
        _grid(ax)
    axes[0, 0].legend(fontsize=9)
    _finish(fig, path, f"Fig. 4 - scenario 1, converter currents ({mode})")


def fig5_voltages(path, s1runs, mode="centralised"):
    fig, axes = plt.subplots(3, 2, figsize=(13, 11))
    for ax, sig, title in zip(axes.flat, ("u1_d", "u1_q", "u2_d", "u2_q", "v_dc", "v_cd"),
                              ("(a) VSC1 d-axis voltage u1_d", "(b) VSC1 q-axis voltage u1_q",
                               "(c) VSC2 d-axis voltage u2_d", "(d) VSC2 q-axis voltage u2_q",
                               "DC-link voltage v_dc", "series capacitor voltage v_cd")):
        for name in ex.COMPARED:
            r = s1runs[(mode, name)]
            ax.plot(r["time"], r[sig], color=COLORS[name], lw=1.0, label=name)
        ax.set_title(title)
        ax.set_ylabel(f"{sig} [pu]")
        ax.set_xlabel("time [s]")
        _grid(ax)
    axes[0, 0].legend(fontsize=9)
    _finish(fig, path, f"Fig. 5 - scenario 1, controller outputs and DC link ({mode})")


def fig6_chattering(path, fine, s1):
    fig, axes = plt.subplots(3, 2, figsize=(13, 11))
    ft, dft = fine["FT-C"], fine["DFT-C"]
    for ax, sig in ((axes[0, 0], "P_r"), (axes[0, 1], "Q_r")):
        t = ft["time"]
        ax.plot(dft["time"], dft[sig], color=COLORS["DFT-C"], lw=0.6, label="DFT-C (sign)")
        ax.plot(t, ft[sig], color=COLORS["FT-C"], lw=1.2, label="FT-C (tanh)")
        ax.plot(t, ex.held(s1, "P_ref" if sig == "P_r" else "Q_ref", t), "k--", lw=1,
                label="reference")
        ax.set_xlim(0.3, 0.55)
        m = ex.window(t, 0.305, 0.55)
        lo, hi = min(ft[sig][m].min(), dft[sig][m].min()), max(ft[sig][m].max(), dft[sig][m].max())
        ax.set_ylim(lo - 0.1 * (hi - lo + 1e-4), hi + 0.1 * (hi - lo + 1e-4))
        ax.set_title(f"{sig}, 0.3 - 0.55 s")
        ax.legend(fontsize=8)
    for ax, sig, (a, b) in ((axes[1, 0], "u2_d", (0.6, 0.602)), (axes[1, 1], "v_dc", (0.6, 0.602)),
                            (axes[2, 0], "u1_d", (0.6, 0.602)), (axes[2, 1], "P_r", (0.6, 0.602))):
        for name, r in (("DFT-C", dft), ("FT-C", ft)):
            m = ex.window(r["time"], a, b)
            ax.plot(r["time"][m] * 1e3, r[sig][m], color=COLORS[name], lw=0.8, label=name,
                    marker="." if name == "DFT-C" else None, ms=2)
        ax.set_title(f"{sig}, zoom {a * 1e3:g} - {b * 1e3:g} ms (every output sample)")
        ax.set_xlabel("time [ms]")
        ax.legend(fontsize=8)
    for ax in axes.flat:
        _grid(ax)
        ax.set_ylabel("pu")
    axes[0, 0].set_xlabel("time [s]")
    axes[0, 1].set_xlabel("time [s]")
    _finish(fig, path, "Fig. 6 - chattering: discontinuous FT-C (DFT-C) against FT-C (centralised)")


def fig7_observer(path, s1runs, s1, bias):
    dec, cen = s1runs[("decentralised", "FT-C")], s1runs[("centralised", "FT-C")]
    fig, axes = plt.subplots(3, 2, figsize=(13, 11))
    t = dec["time"]
    ax = axes[0, 0]
    ax.plot(t, dec["vr_err_d"], label="error d (vr_hat_d - v_rd)")
    ax.plot(t, dec["vr_err_q"], label="error q (vr_hat_q - v_rq)")
    ax.set_title("(a) estimation error of v_r, decentralised FT-C")
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    m = t <= 0.003 + ex.T_EPS
    ax.plot(t[m] * 1e3, np.hypot(dec["vr_err_d"], dec["vr_err_q"])[m], marker=".", label="|error|")
    ax.set_title("(b) |error| in the first 3 ms (theta_hat(0) = (1, 0))")
    ax.set_xlabel("time [ms]")
    ax = axes[1, 0]
    ax.plot(t, np.hypot(dec["vr_err_d"], dec["vr_err_q"]), label="|vr_hat - v_r| (FMU)")
    ax.plot(t, bias, "k--", lw=1, label="0.1 |Z_nom| |i|: the +10 % line mismatch")
    ax.set_ylim(0, max(0.05, 1.3 * float(np.max(bias))))
    ax.set_title("(c) |estimation error| against the bias the plant mismatch predicts")
    ax.legend(fontsize=8)
    for ax, sig in ((axes[1, 1], "P_r"), (axes[2, 0], "Q_r")):
        ax.plot(t, ex.held(s1, "P_ref" if sig == "P_r" else "Q_ref", t), "k--", lw=1,
                label="reference", drawstyle="steps-post")
        ax.plot(cen["time"], cen[sig], color="tab:blue", lw=1.1, label="centralised (v_r measured)")
        ax.plot(t, dec[sig], color="tab:purple", lw=1.1, ls="-", label="decentralised (observer)")
        ax.set_title(f"({'d' if sig == 'P_r' else 'e'}) {sig}, FT-C")
        ax.legend(fontsize=8)
    ax = axes[2, 1]
    ax.plot(cen["time"], cen["P_r"] - ex.held(s1, "P_ref", cen["time"]), color="tab:blue",
            label="P_r - P*, centralised")
    ax.plot(t, dec["P_r"] - ex.held(s1, "P_ref", t), color="tab:purple",
            label="P_r - P*, decentralised")
    ax.set_ylim(-0.02, 0.02)
    ax.set_title("(f) P tracking error, FT-C")
    ax.legend(fontsize=8)
    for ax in axes.flat:
        _grid(ax)
        if ax is not axes[0, 1]:
            ax.set_xlabel("time [s]")
    _finish(fig, path, "Fig. 7 - adaptive observer: estimation of v_r and tracking without communication")


def fig12_settling(path, settle, example):
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.2))
    marks = ["o", "s", "^"]
    for ax, sweep, xlabel in ((axes[0], "beta", "beta (alpha = 0.5)"),
                              (axes[1], "alpha", "alpha (beta = 1)")):
        rows = [r for r in settle if r["sweep"] == sweep]
        for j, e0 in enumerate(sorted({r["e0"] for r in rows}, reverse=True)):
            sel = sorted((r for r in rows if r["e0"] == e0), key=lambda r: r[sweep])
            x = [r[sweep] for r in sel]
            ax.plot(x, [r["T_bound"] * 1e3 for r in sel], "-", color=f"C{j}",
                    label=f"bound T (to 0), |e0| = {e0:.2f}")
            ax.plot(x, [r["T_pred"] * 1e3 for r in sel], ":", color=f"C{j}",
                    label=f"same closed loop, to 2 % of |e0|")
            ax.plot(x, [r["T_meas"] * 1e3 for r in sel], marks[j % 3], color=f"C{j}", ms=7,
                    mfc="none", label=f"FMU, settled to 2 % of |e0|")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("settling time [ms]")
        if sweep == "beta":
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.set_xticks(x)
            ax.set_xticklabels([f"{v:g}" for v in x], rotation=45 if len(x) > 4 else 0)
        _grid(ax)
        ax.legend(fontsize=7)
    axes[0].set_title("(a) settling time against beta")
    axes[1].set_title("(b) settling time against alpha")
    ax = axes[2]
    if example is not None:
        t, e, V = example
        ax.plot((t - ex.T_STEP12) * 1e3, np.abs(e), label="|e| of i_sh1q")
        ax.plot((t - ex.T_STEP12) * 1e3, V / ex.L_SH, label="V / L_hat (Eq. 15, all channels)")
        ax.set_yscale("log")
        ax.set_ylim(1e-8, 2)
        ax.set_xlim(-0.1, 1.5)
        ax.set_xlabel("time after the step [ms]")
        ax.legend(fontsize=8)
    ax.set_title("(c) beta = 1, alpha = 0.5: error and Lyapunov function")
    _grid(ax)
    _finish(fig, path, "Fig. 12 - finite-time convergence of FT-C (mu = rho = 0, nominal plant, "
                       "step of the VSC1 q-current reference)")


def fig13_bode(path, fam, curves, delays):
    """curves[(K, tau)] = (f, T) closed loop of the delayed-loop model."""
    cols = [0.0] + list(delays)
    fig, axes = plt.subplots(2, len(cols), figsize=(5.2 * len(cols), 8), sharex=True)
    for c, tau in enumerate(cols):
        for j, k in enumerate(sorted({k for k, _ in curves})):
            f, T = curves[(k, tau)]
            axes[0, c].semilogx(f, 20 * np.log10(np.abs(T)), color=f"C{j}", lw=0.8, label=f"K = {k}")
            axes[1, c].semilogx(f, np.degrees(np.angle(T)), color=f"C{j}", lw=0.5)
        axes[0, c].set_title(f"{fam}, delay {tau * 1e3:g} ms")
        axes[0, c].set_ylim(-60, 40)
        axes[1, c].set_xlabel("frequency [Hz]")
        for ax in axes[:, c]:
            _grid(ax)
        axes[0, c].legend(fontsize=8)
    axes[0, 0].set_ylabel("magnitude [dB]")
    axes[1, 0].set_ylabel("phase [deg]")
    _finish(fig, path, f"Fig. 13 - closed current loop P_ref -> P_r identified from the FMU, "
                       f"with the delay in the loop ({fam}, gains x K)")


def fig13_fmu(path, vr_curves, delay_runs, gains, delays):
    fig, axes = plt.subplots(2, 2, figsize=(14, 9))
    k = max(gains)
    for j, tau in enumerate([0.0] + list(delays)):
        key = ("PI-C", k, tau)
        if key not in vr_curves:
            continue
        f, H = vr_curves[key]
        axes[0, 0].semilogx(f, 20 * np.log10(np.abs(H) + 1e-12), color=f"C{j}", lw=0.6,
                            label=f"delay {tau * 1e3:g} ms", zorder=3 - j)
        axes[1, 0].semilogx(f, np.degrees(np.angle(H)), color=f"C{j}", lw=0.5, zorder=3 - j)
    axes[0, 0].set_title(f"FMU: Vr_angle -> P_r (PI-C x {k}), the delay on the communicated v_r")
    axes[0, 0].set_ylabel("magnitude [dB pu/rad]")
    axes[1, 0].set_ylabel("phase [deg]")
    axes[1, 0].set_xlabel("frequency [Hz]")
    axes[0, 0].legend(fontsize=7)
    for (fam, k, tau), r in delay_runs.items():
        if not len(r.get("time", [])):
            continue
        ax = axes[0, 1] if fam == "PI-C" else axes[1, 1]
        ls = "-" if tau > 0 else "--"
        ax.plot(r["time"], r["P_r"], ls=ls, lw=1, label=f"{fam} x{k}, comm_delay {tau * 1e3:g} ms"
                + ("" if r.get("_ok", True) else " (FMU error)"))
    for ax, fam in ((axes[0, 1], "PI-C"), (axes[1, 1], "ECN-C")):
        ax.axvline(ex.DELTA_STEP_AT, color="0.5", lw=0.8)
        ax.axvline(ex.DELTA_STEP_AT + 0.1, color="0.5", lw=0.8, ls=":")
        ax.set_title(f"time domain, {fam}: load angle step at {ex.DELTA_STEP_AT:g} s")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("P_r [pu]")
        ax.legend(fontsize=7)
    for ax in axes.flat:
        _grid(ax)
    _finish(fig, path, "Fig. 13 (FMU) - the FMU's communication delay acts on v_r in the reference "
                       "calculator: frequency and time response")


def fig_mc(path, mc, n_samples):
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    for ax, m in zip(axes, ("MISE_P", "MISE_Q")):
        data = [np.asarray(mc[name][m]) for name in ex.CONTROLLERS]
        data = [d[np.isfinite(d)] for d in data]
        ax.boxplot(data, tick_labels=list(ex.CONTROLLERS), whis=(5, 95), showfliers=True)
        for i, d in enumerate(data):
            x = np.random.default_rng(i).normal(i + 1, 0.05, len(d))
            ax.plot(x, d, ".", color=COLORS[list(ex.CONTROLLERS)[i]], alpha=0.3, ms=3)
        ax.set_yscale("log")
        ax.set_title(f"{m} over {n_samples} plants (whiskers 5-95 %)")
        _grid(ax)
    _finish(fig, path, "Monte Carlo: plant.* uniform within +-10 % of nominal, scenario 1, centralised")


def fig14_wind(path, df):
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.plot(df["time"], df["wind_p"] * 100.0, color="tab:green")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("MW")
    ax.set_title("Fig. 14 - aggregated wind-farm active power (examples/ieee30, synthetic profile)")
    _grid(ax)
    _finish(fig, path)


def fig15_ieee30(path, df):
    fig, axes = plt.subplots(2, 1, figsize=(11, 8), sharex=True)
    for ax, s in zip(axes, ("P", "Q")):
        ax.plot(df["time"], df[f"hpfc.{s}_12"], color="tab:blue", label="with HPFC (P_r, Q_r)")
        ax.plot(df["time"], df[f"plain.{s}_12"], color="tab:red", label="without HPFC (line 1-2)")
        ax.plot(df["time"], df[f"{s}_ref"], "k--", lw=1, label="schedule")
        ax.set_ylabel(f"{s} into bus 2 [pu]")
        _grid(ax)
        ax.legend(fontsize=8)
    axes[1].set_xlabel("time [s]")
    _finish(fig, path, "Fig. 15 - IEEE 30-bus, HPFC on branch 1-2 holding the scheduled flow")
