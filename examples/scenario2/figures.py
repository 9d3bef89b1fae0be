"""The figures of scenario 2 (the paper's Figs. 8-11 and P_r, Q_r) from a list of master.Run."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import master as m  # noqa: E402

DPI = 110
PHASE_COLORS = {"a": "tab:red", "b": "tab:green", "c": "tab:blue"}
T_VIEW = (0.15, 0.4)  # the paper's Fig. 8 spans 0.15-0.4 s


def _style(r):
    s = r.settings
    color = {(2, True): "tab:purple", (2, False): "tab:blue", (1, True): "tab:orange",
             (1, False): "tab:green"}[(s["converter_model"], s["observer"])]
    ls = "-" if r.extra.get("fault_key", "paper") == "paper" else "--"
    return dict(color=color, ls=ls, lw=1.0)


def _label(r):
    s = r.settings
    lab = (f"{'NPC' if s['converter_model'] == 2 else 'average'}, "
           f"{'dec.' if s['observer'] else 'cen.'}, {m._name(s['controller'])}, "
           f"{'deep' if r.extra.get('fault_key') == 'deep' else 'paper'} fault")
    if not r.ok:
        lab += f" - FMU error at {r.table['time'].iloc[-1]:.4f} s"
    return lab


def _shade(ax, runs):
    r = runs[0]
    ax.axvspan(r.settings["t_on"], r.settings["t_off"], color="0.9", zorder=0)


def _legend_below(fig, ax, title, ncol=4):
    """The runs' legend under the panels (it would hide the fault in any corner)."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=12)
    rows = (len(labels) + ncol - 1) // ncol
    fig.tight_layout(rect=(0, min(0.4, 0.035 * rows * 8 / fig.get_size_inches()[1]) + 0.01, 1, 0.95))


def _finish(fig, path, title):
    fig.suptitle(title, fontsize=12)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def featured(runs):
    """The run of Figs. 10-11: the switching model, decentralised (the paper's case),
    FT-C, paper fault; else the closest one there is."""
    def rank(r):
        s = r.settings
        return (s["converter_model"] != 2, not r.ok, not s["observer"], s["controller"] != 1,
                r.extra.get("fault_key", "paper") != "paper")
    return sorted(runs, key=rank)[0]


def fig8_voltage(path, runs):
    fig, axes = plt.subplots(2, 2, figsize=(13, 8), sharex=True,
                             gridspec_kw=dict(height_ratios=(3, 2)))
    for col, (mag, ang, where) in enumerate((("Vs_mag", "Vs_angle", "sending-end terminal v_s"),
                                             ("Vr_mag", "Vr_angle", "receiving-end terminal v_r"))):
        for r in runs:
            t = r.table["time"]
            axes[0, col].plot(t, r.table[mag], label=_label(r), drawstyle="steps-pre", **_style(r))
            axes[1, col].plot(t, np.degrees(r.table[ang]), drawstyle="steps-pre", **_style(r))
        axes[0, col].set_ylim(0, 1.1)
        axes[0, col].set_ylabel("magnitude [pu]")
        axes[0, col].set_title(f"|{where.split()[-1]}| at the {' '.join(where.split()[:-1])}")
        axes[1, col].set_ylabel("angle [deg]")
        axes[1, col].set_title(f"angle of {where.split()[-1]} (frame of the pre-fault v_s)")
        axes[1, col].set_xlabel("time [s]")
    for ax in axes.flat:
        _shade(ax, runs)
        ax.set_xlim(*T_VIEW)
        ax.grid(True, alpha=0.3)
    _legend_below(fig, axes[0, 0], "Fig. 8 - voltage sag at the HPFC terminals (two-bus network, "
                                   "fault at the middle of line 2, 0.2-0.3 s)")
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig9_dc(path, runs):
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.4))
    for r in runs:
        axes[0].plot(r.table["time"], r.table["v_dc"], label=_label(r), **_style(r))
    axes[0].axhspan(0.8, 1.2, color="tab:green", alpha=0.06, zorder=0)
    axes[0].set_title("v_dc (band: +-20 % of v_dc*)")
    f = featured(runs)
    t = f.table["time"]
    if "v_C1" in f.table:
        axes[1].plot(t, f.table["v_C1"], color="tab:red", lw=0.9, label="v_C1 (upper half)")
        axes[1].plot(t, f.table["v_C2"], color="tab:blue", lw=0.9, label="v_C2 (lower half)")
        axes[1].plot(t, f.table["v_dc"], color="k", lw=1.1, label="v_dc = (v_C1 + v_C2) / 2")
        axes[1].set_title(f"split DC link: {_label(f)}")
    else:
        axes[1].plot(t, f.table["v_dc"], color="k", lw=1.1, label="v_dc")
        axes[1].set_title(f"{_label(f)} (no v_C1, v_C2: average model)")
    for ax in axes:
        _shade(ax, runs)
        ax.set_xlim(*T_VIEW)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("pu")
        ax.grid(True, alpha=0.3)
    axes[1].legend(fontsize=7, loc="upper right")
    _legend_below(fig, axes[0], "Fig. 9 - DC-link voltage through the fault (VSC1 regulates it)")
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig10_leg_voltages(path, runs, cycle):
    f = featured(runs)
    a, b = cycle
    tab = f.table
    sel = (tab["time"] >= a - 1e-9) & (tab["time"] <= b + 1e-9)
    fig, axes = plt.subplots(4, 1, figsize=(12, 9), sharex=True)
    if sel.sum() < 3:
        axes[0].text(0.5, 0.5, f"not available: the run ended at {tab['time'].iloc[-1]:.4f} s "
                     f"({f.error})", ha="center", va="center", wrap=True, fontsize=9,
                     transform=axes[0].transAxes)
    for ax, p in zip(axes[:3], "abc"):
        ax.plot(1e3 * tab["time"][sel], tab[f"u2_{p}"][sel], color=PHASE_COLORS[p], lw=0.8,
                drawstyle="steps-pre")
        ax.set_ylabel(f"u2_{p} [pu]")
        ax.grid(True, alpha=0.3)
    axes[3].plot(1e3 * tab["time"][sel], (tab["u2_a"] - tab["u2_b"])[sel], color="k", lw=0.8,
                 drawstyle="steps-pre")
    axes[3].set_ylabel("u2_a - u2_b [pu]")
    axes[3].grid(True, alpha=0.3)
    axes[3].set_xlabel("time [ms]")
    dt = float(np.median(np.diff(tab["time"][sel]))) if sel.sum() > 2 else float("nan")
    src = "" if f.phase_source == "FMU" else " - phase values from the dq outputs"
    _finish(fig, path, f"Fig. 10 - VSC2 leg voltages (to the DC neutral point) over one cycle "
                       f"of the fault, {a:g}-{b:g} s, sampled every {1e6 * dt:.0f} us\n"
                       f"{_label(f)}{src}")


def fig11_currents(path, runs):
    f = featured(runs)
    tab = f.table
    fig, axes = plt.subplots(2, 1, figsize=(12, 7.5))
    for p in "abc":
        axes[0].plot(tab["time"], tab[f"i_sh2_{p}"], color=PHASE_COLORS[p], lw=0.7,
                     label=f"i_sh2_{p}")
    axes[0].plot(tab["time"], np.hypot(tab["i_sh2d"], tab["i_sh2q"]), color="k", lw=1.0,
                 label="|i_sh2| (dq)")
    axes[0].set_xlim(*T_VIEW)
    axes[0].set_title(_label(f) + ("" if f.phase_source == "FMU" else " - phases from dq"))
    for r in runs:
        if r.extra.get("fault_key", "paper") == "paper":
            axes[1].plot(r.table["time"], np.hypot(r.table["i_sh2d"], r.table["i_sh2q"]),
                         label=_label(r), **_style(r))
    axes[1].set_xlim(*T_VIEW)
    axes[1].set_title("|i_sh2| (VSC2 current magnitude), paper fault")
    for ax in axes:
        _shade(ax, runs)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("pu (FMU current base)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    _finish(fig, path, "Fig. 11 - VSC2 phase currents through the fault")


def fig_power(path, runs):
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.4))
    for ax, key in zip(axes, ("P_r", "Q_r")):
        for r in runs:
            ax.plot(r.table["time"], r.table[key], label=_label(r), **_style(r))
        ax.axhline(m.P_REF if key == "P_r" else m.Q_REF, color="k", ls=":", lw=1)
        _shade(ax, runs)
        ax.set_xlim(*T_VIEW)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("pu")
        ax.set_title(f"{key} at bus r (carrier-period mean for the NPC model)")
        ax.grid(True, alpha=0.3)
    _legend_below(fig, axes[0], "Active and reactive power delivered into bus r through the fault")
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


FIGURES = ("scenario2_fig8_voltage.png", "scenario2_fig9_dc.png", "scenario2_fig10_u2.png",
           "scenario2_fig11_i_sh2.png", "scenario2_power.png")


def all_figures(out_dir, runs, fig10_cycle=(0.26, 0.28)):
    paths = [out_dir / n for n in FIGURES]
    fig8_voltage(paths[0], runs)
    fig9_dc(paths[1], runs)
    fig10_leg_voltages(paths[2], runs, fig10_cycle)
    fig11_currents(paths[3], runs)
    fig_power(paths[4], runs)
    return paths
