"""The carrier sweep of the report (issue 26, item 3): the three-level model (converter_model
= 2) at constant inputs (scenario 1's first segment), the four controllers, f_carrier from
1 to 20 kHz, with and without the computation delay when the FMU has that parameter; the
measured stability and P_r error next to the boundary report_tool/carrier.py predicts.

The runs are Dask tasks like the others (worker.simulate); the prediction is computed in
the client (numpy, a few seconds).
"""

import math

import numpy as np

from . import carrier as th
from . import experiments as ex

P_STAR = ex.OPERATING["P_ref"]
# "tracks": the run completed, v_dc stayed within 5 % of 1 and the mean P_r within 2 % of P*
VDC_BAND, P_BAND = 0.05, 0.02
DELAY_PARAMETER = "computation_delay"


def grid(cfg):
    """The carriers swept: log-spaced from 1 to 20 kHz, plus 2, 5 and 10 kHz (the
    specified carrier, the issue's collapse, the default)."""
    n = 6 if cfg.quick else 16
    fcs = set(np.round(np.logspace(3, math.log10(2e4), n), -1)) | {2000.0, 5000.0, 10000.0}
    return sorted(float(f) for f in fcs)


def stop_time(cfg):
    return 0.06 if cfg.quick else 0.1


def delay_settings(variables):
    """(False, True) when the FMU has the computation-delay parameter, else (None,): the
    FMU's only behaviour (the command applied in the half period it was sampled in)."""
    return (False, True) if DELAY_PARAMETER in variables else (None,)


def specs(cfg, variables):
    stop = stop_time(cfg)
    out = []
    for delay in delay_settings(variables):
        for name, code in ex.CONTROLLERS.items():
            for fc in grid(cfg):
                start = {"converter_model": 2, "controller": code, "observer": False, "f_carrier": fc}
                if delay is not None:
                    start[DELAY_PARAMETER] = delay
                out.append({"tag": ("carrier", delay, name, fc), "stop_time": stop,
                            "output_interval": 1e-4, "start_values": start, "input": ex.steps(stop, []),
                            "outputs": ("P_r", "Q_r", "v_dc"), "keep": "trace"})
    return out


def metrics(res, stop):
    """A run's figures: completed, the largest |v_dc - 1| over the run, the mean P_r error
    over the second half (relative to P*), its peak-to-peak there, and the verdict."""
    d = res["data"] or {}
    t = np.asarray(d.get("time", []))
    out = {"ok": bool(res["ok"]), "error": res["error"], "t_end": float(t[-1]) if len(t) else 0.0}
    if len(t):
        vdc = np.asarray(d["v_dc"])
        out["vdc_dev"] = float(np.max(np.abs(vdc - 1.0)))
        m = t >= 0.5 * stop - 1e-9
        if m.any():
            P = np.asarray(d["P_r"])[m]
            out["P_err"] = float((P.mean() - P_STAR) / P_STAR)
            out["P_pp"] = float(np.ptp(P))
    if not res["ok"]:
        out["verdict"] = "collapsed"
    elif out.get("vdc_dev", math.inf) <= VDC_BAND and abs(out.get("P_err", math.inf)) <= P_BAND:
        out["verdict"] = "tracks"
    else:
        out["verdict"] = "bounded, off"
    return out


def _law_of(name):
    return th.Law("PI") if name == "PI-C" else th.Law("K")


SMALL_CYCLE = 0.05  # a predicted limit cycle below this error amplitude (pu) counts as tracking


def predicted_class(v):
    """'stable' (or a limit cycle below SMALL_CYCLE), 'limit cycle', 'unstable'."""
    if v == "stable" or (v.startswith("limit cycle") and float(v.split()[-1]) < SMALL_CYCLE):
        return "stable"
    return "limit cycle" if v.startswith("limit cycle") else "unstable"


def predicted_ranges(delays, n=81):
    """Per delay setting and controller: the carrier ranges (Hz) in which the analysis
    predicts the loop stable (a limit cycle below SMALL_CYCLE included)."""
    fcs = np.logspace(3, math.log10(2e4), n)
    out = {}
    for delay in delays:
        d = bool(delay)
        rows = th.prediction(fcs, delays=(d,))[d]
        for name in ex.CONTROLLERS:
            ok = [predicted_class(r["verdict"][name]) == "stable" for r in rows]
            ranges, start, prev = [], None, None
            for fc, s in zip(fcs, ok):
                if s and start is None:
                    start = fc
                if not s and start is not None:
                    ranges.append((float(start), float(prev)))
                    start = None
                prev = fc
            if start is not None:
                ranges.append((float(start), float(fcs[-1])))
            out[(delay, name)] = ranges
    return out


MEASURED = ("tracks", "bounded, off", "collapsed")
PREDICTED = ("stable", "limit cycle", "unstable")


def _disagreements(confusion):
    """Runs the prediction gets wrong: predicted unstable but tracking, or predicted
    stable or in a limit cycle but collapsed."""
    return (confusion[("unstable", "tracks")] + confusion[("stable", "collapsed")]
            + confusion[("limit cycle", "collapsed")])


def analyse(raw, cfg, variables):
    stop = stop_time(cfg)
    runs = {}
    for res in raw:
        _, delay, name, fc = res["tag"]
        runs[(delay, name, fc)] = metrics(res, stop)
    delays = delay_settings(variables)
    table = th.prediction(grid(cfg), delays=(False, True))

    def confusion_for(assume):
        """The confusion matrix with each run compared to the prediction of `assume(delay)`."""
        cm = {(p, m): 0 for p in PREDICTED for m in MEASURED}
        for (delay, name, fc), m in runs.items():
            row = next(r for r in table[assume(delay)] if r["f_carrier"] == fc)
            cm[(predicted_class(row["verdict"][name]), m["verdict"])] += 1
        return cm

    # An FMU without the parameter has one timing: identify it as the prediction that gets
    # fewer runs wrong (and say so).
    identified = None
    if delays == (None,):
        wrong = {d: _disagreements(confusion_for(lambda _: d)) for d in (False, True)}
        identified = min(wrong, key=wrong.get)

    def assume(delay):
        return identified if delay is None else bool(delay)

    confusion = confusion_for(assume)
    for (delay, name, fc), m in runs.items():
        row = next(r for r in table[assume(delay)] if r["f_carrier"] == fc)
        m["predicted"] = row["verdict"][name]
    ranges = predicted_ranges((False, True), n=41 if cfg.quick else 81)
    pred = {(d, n): ranges[(assume(d), n)] for d in delays for n in ex.CONTROLLERS}
    out = {"runs": runs, "pred": pred, "table": table, "delays": delays, "grid": grid(cfg),
           "stop": stop, "confusion": confusion, "resonances": th.resonances(),
           "identified": identified}
    if identified is not None:
        out["wrong"] = wrong
    return out


def agreement(C):
    """The confusion matrix in words: of the runs predicted stable / unstable, how many
    tracked, stayed bounded off their reference, collapsed."""
    cm = C["confusion"]
    parts = []
    for p in PREDICTED:
        n = sum(cm[(p, m)] for m in MEASURED)
        if n:
            parts.append(f"of {n} runs predicted {p} " + ", ".join(f"{cm[(p, m)]} {m}" for m in MEASURED))
    return "; ".join(parts)


def _fmt_ranges(ranges):
    if not ranges:
        return "none"
    return ", ".join(f"{a / 1e3:.3g}-{b / 1e3:.3g}" for a, b in ranges) + " kHz"


def _delay_label(delay, identified=None):
    if delay is None:
        return ("the FMU's own timing (it has no computation_delay parameter), "
                + ("identified as one sample of delay" if identified else
                   "identified as no delay" if identified is not None else "unknown"))
    return {False: "computation_delay = 0", True: "computation_delay = 1"}[delay]


def verdict(C):
    """C1: the specified 2 kHz carrier, from the sweep."""
    delays = C["delays"]
    parts, good, n = [], 0, 0
    for delay in delays:
        for name in ex.CONTROLLERS:
            m = C["runs"].get((delay, name, 2000.0))
            if m is None:
                continue
            n += 1
            good += m["verdict"] == "tracks"
            detail = (f"error at {m['t_end'] * 1e3:.3g} ms" if not m["ok"] else
                      f"P_r {100 * m['P_err']:+.3g} %, max |v_dc - 1| {m['vdc_dev']:.3g}")
            parts.append(f"{name}{' delay' if delay else ''}: {detail}")
    res = C["resonances"]
    text = ("three-level model, constant inputs, at 2 kHz: " + "; ".join(parts)
            + f" (criterion: v_dc within {100 * VDC_BAND:g} %, mean P_r within {100 * P_BAND:g} %); "
            f"the sampled-loop analysis (docs/model.md section 2.2): {agreement(C)}; "
            f"VSC2's resonance (L_sh2 with C || L_line) at {res['L_sh2_C_line']:.0f} Hz")
    v = "reproduced" if good == n and n else ("partly reproduced" if good else "not reproduced")
    return v, text


def figure(path, C):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .figures import COLORS, DPI

    delays = C["delays"]
    names = list(ex.CONTROLLERS)
    fig, axes = plt.subplots(2, len(delays), figsize=(9 * len(delays), 10), squeeze=False)
    f2 = C["resonances"]["L_sh2_C_line"]
    for col, delay in enumerate(delays):
        top, bot = axes[0, col], axes[1, col]
        for k, name in enumerate(names):
            fcs = [fc for fc in C["grid"] if (delay, name, fc) in C["runs"]]
            ms = [C["runs"][(delay, name, fc)] for fc in fcs]
            dv = [m.get("vdc_dev", math.nan) if m["ok"] else 3.0 for m in ms]
            pe = [abs(m.get("P_err", math.nan)) if m["ok"] else 3.0 for m in ms]
            c = COLORS[name]
            top.plot(fcs, np.maximum(dv, 1e-5), "-", color=c, lw=1, alpha=0.6)
            bot.plot(fcs, np.maximum(pe, 1e-5), "-", color=c, lw=1, alpha=0.6)
            for x, y1, y2, m in zip(fcs, dv, pe, ms):
                mk = "x" if not m["ok"] else ("o" if m["verdict"] == "tracks" else "s")
                top.plot(x, max(y1, 1e-5), mk, color=c, ms=6, mfc="none" if mk == "s" else c)
                bot.plot(x, max(y2, 1e-5), mk, color=c, ms=6, mfc="none" if mk == "s" else c)
            top.plot([], [], "-o", color=c, label=name)
            # predicted stable carriers: a bar per controller under the top of the panel
            y = 8.0 * 0.55 ** k
            for a, b in C["pred"][(delay, name)]:
                top.plot([a, b], [y, y], color=c, lw=5, alpha=0.7, solid_capstyle="butt")
            top.text(910, y, f"{name} predicted", color=c, fontsize=7, va="center")
        for ax in (top, bot):
            ax.set_xscale("log")
            ax.set_yscale("log")
            for n in (1, 3, 5):  # the resonance aliased to the Nyquist frequency
                ax.axvline(f2 / n, color="k", ls=":", lw=1)
            for n in (2, 4):  # ... and to 0 Hz
                ax.axvline(f2 / n, color="0.4", ls="-.", lw=0.8)
            ax.set_xlim(800, 2.2e4)
            ax.grid(True, which="both", alpha=0.3)
        top.axhline(VDC_BAND, color="k", ls="--", lw=0.8)
        bot.axhline(P_BAND, color="k", ls="--", lw=0.8)
        top.set_ylim(5e-5, 12)
        bot.set_ylim(5e-5, 12)
        top.set_ylabel("max |v_dc - 1| [pu]  (x: FMU error, plotted at 3)")
        bot.set_ylabel("|mean P_r - P*| / P* over the second half")
        bot.set_xlabel("f_carrier [Hz]  (sampling at 2 f_carrier)")
        top.set_title(f"{_delay_label(delay, C.get('identified'))}\nbars: carriers predicted stable; VSC2's resonance "
                      f"f_2 = {f2:.0f} Hz aliased\nto the Nyquist frequency at f_c = f_2/(2n+1) "
                      "(dotted), to 0 Hz at f_c = f_2/(2n) (dash-dot)", fontsize=9)
        top.legend(fontsize=8, loc="lower left")
    fig.suptitle("Three-level model against f_carrier: o tracks, open square bounded but off, "
                 "x collapsed", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def index_section(w, C, fmt, md_table):
    res = C["resonances"]
    w("## The carrier limit: the three-level model's sampled current loop against f_carrier\n")
    w(f"Issue 26, item 3. The three-level model (converter_model = 2), centralised, constant inputs of "
      f"scenario 1's first segment (P* = {P_STAR:g}, Q* = {ex.OPERATING['Q_ref']:g}), {C['stop']:g} s per "
      "run, each controller at each carrier; 'tracks' = the run completed, max |v_dc - 1| <= "
      f"{VDC_BAND:g} and the mean P_r over the second half within {100 * P_BAND:g} % of P*. The "
      "prediction (report_tool/carrier.py, docs/model.md section 2.2, 'The carrier limit'): the "
      "average circuit under the modulator's hold, sampled every T_s = 1/(2 f_carrier), with the "
      "controller linearised (gain K = mu + rho g_m eps = 4 on every channel for FT-C, ECN-C, DFT-C; "
      "PI-C's gains), the averaged v_c measurement and, where set, one sample of computation delay; "
      "FT-C's and DFT-C's sig^alpha and sign through their describing functions. VSC2's current path "
      f"resonates at {res['L_sh2_C_line']:.0f} Hz (L_sh2 in series with C || L_line; the line with C "
      f"alone at {res['line_C']:.0f} Hz).\n")
    if C["delays"] == (None,):
        wrong = C["wrong"]
        w("This FMU has no `computation_delay` parameter, so only its own timing is swept; it is "
          "compared with the prediction that gets fewer runs wrong (predicted unstable but tracking, "
          f"or predicted stable or in a limit cycle but collapsed): {wrong[False]} runs wrong without "
          f"a delay, {wrong[True]} with one sample of delay.\n")
    for delay in C["delays"]:
        w(f"**{_delay_label(delay, C.get('identified'))}**. Predicted stable carriers: "
          + "; ".join(f"{n} {_fmt_ranges(C['pred'][(delay, n)])}" for n in ex.CONTROLLERS) + ".\n")
        rows = []
        for fc in C["grid"]:
            row = [f"{fc:g}"]
            for n in ex.CONTROLLERS:
                m = C["runs"].get((delay, n, fc))
                if m is None:
                    row.append("-")
                elif not m["ok"]:
                    row.append(f"collapsed at {m['t_end'] * 1e3:.3g} ms (predicted: {m['predicted']})")
                else:
                    row.append(f"{m['verdict']}: P_r {100 * m['P_err']:+.3g} %, |dv_dc| {fmt(m['vdc_dev'])} "
                               f"(predicted: {m['predicted']})")
            rows.append(row)
        w(md_table(["f_carrier [Hz]"] + list(ex.CONTROLLERS), rows))
        w("")
    for delay in (False, True):
        rows = [[f"{r['f_carrier']:g}", fmt(r["K_max"]), f"{r['KT_L']:.2f}",
                 f"{r['rho_K']:.3f} at {r['f_K']:.0f} Hz", f"{r['rho_PI']:.3f} at {r['f_PI']:.0f} Hz",
                 ", ".join(f"{n} {v}" for n, v in r["verdict"].items())]
                for r in C["table"][delay]]
        w(f"Prediction, {'one sample of computation delay' if delay else 'no computation delay'} "
          "(K_max: the largest gain on every channel up to which the loop is stable; |z|: the largest "
          "eigenvalue of the sampled loop and its frequency):\n")
        w(md_table(["f_carrier [Hz]", "K_max", "K_max T_s / L_sh2", "|z| K = 4", "|z| PI-C",
                    "predicted"], rows))
        w("")
    w(f"Prediction against measurement: {agreement(C)}.\n")
    w("![carrier sweep](fig_carrier.png)\n")
