#!/usr/bin/env python3
"""ANDES: the HPFC in place of one of the three tie-line circuits of Kundur's two-area
system (ANDES's kundur_full case, line Line_4, bus 7 -> bus 8), a three-phase fault at
bus 9 next to it, with and without the HPFC, at macro steps of 10 ms and 1 ms.

    .venv/bin/python examples/andes/kundur.py [--duration 5] [--out-dir out]

Writes DIR/andes_kundur.csv and DIR/andes_kundur.png (rotor angles and speeds, the
branch flow, bus voltages) and prints the coupling's stability figures. See README.md.
"""

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[2]
CASE = "kundur/kundur_full.xlsx"
LINE = "Line_4"  # one of the three 7-8 circuits between the areas
FAULT_BUS, FAULT_XF = 9, 0.02  # about 0.5 pu retained at the HPFC's bus 8 (docs/model.md section 2.2)
T_ON, T_OFF = 1.0, 1.1  # five cycles
GENS = ("1", "2", "3", "4")  # area 1: 1, 2; area 2: 3, 4


def case():
    import andes

    return andes.get_case(CASE)


def run(duration=5.0, macro_step=0.01, with_hpfc=True, fmu_path=None, progress=False,
        refresh="tds", fault=(FAULT_BUS, T_ON, T_OFF, FAULT_XF)):
    """One ANDES run; the table of AndesCoupling.run plus `P_line`, `Q_line` (what the
    Line_4 path delivers into bus 8: the HPFC's P_r, Q_r, or the line's flow)."""
    from hpfc_grid.andes import AndesCoupling, line_flow, plain_line_flow

    P, Q = plain_line_flow(case(), LINE)
    c = AndesCoupling(case(), LINE if with_hpfc else None, P, Q, macro_step=macro_step,
                      fmu_path=fmu_path, refresh=refresh)
    bus, t_on, t_off, xf = fault
    c.add_fault(bus, t_on, t_off, xf=xf)
    t = c.run(duration, progress=progress)
    if with_hpfc:
        t["P_line"], t["Q_line"] = t["hpfc.P_r"], t["hpfc.Q_r"]
    else:
        ln = c.ss.Line
        i = ln.idx.v.index(LINE)
        t["P_line"], t["Q_line"] = line_flow(t["v.7"], t["a.7"], t["v.8"], t["a.8"],
                                             ln.r.v[i], ln.x.v[i], ln.b.v[i])
    t.attrs.update(runtime_s=c.runtime_s, P_ref=P, Q_ref=Q, macro_step=macro_step,
                   t_off=t_off)
    return t


def interarea(t):
    """Rotor angle of area 1's generator 1 against area 2's generator 3, rad."""
    return t["delta.1"] - t["delta.3"]


def stability(t, window=1.0):
    T_OFF = t.attrs["t_off"]
    """Figures of one run: the inter-area swing's peak-to-peak right after the fault and in
    the last `window` s (a ratio below 1: the swing decays), and the HPFC's largest
    |P_r - P_ref| after clearing + 0.1 s."""
    s = interarea(t)
    early = s[(t.time >= T_OFF) & (t.time < T_OFF + window)]
    late = s[t.time >= t.time.iloc[-1] - window]
    out = dict(swing_early=float(np.ptp(early)), swing_late=float(np.ptp(late)))
    out["decay"] = out["swing_late"] / out["swing_early"]
    after = t[t.time >= T_OFF + 0.1]
    out["P_err"] = float(np.max(np.abs(after.P_line - t.attrs["P_ref"])))
    out["v8_min"] = float(t["v.8"].min())
    return out


def compare(a, b):
    """Largest differences between two runs on a's time grid (b sampled every k-th row)."""
    k = round(a.attrs["macro_step"] / b.attrs["macro_step"])
    b = b.iloc[::k].reset_index(drop=True)
    if len(a) != len(b) or np.max(np.abs(a.time - b.time)) > 1e-9:
        raise ValueError("time grids differ")
    return dict(interarea=float(np.max(np.abs(interarea(a) - interarea(b)))),
                omega=float(max(np.max(np.abs(a[f"omega.{g}"] - b[f"omega.{g}"])) for g in GENS)),
                P_line=float(np.max(np.abs(a.P_line - b.P_line))),
                v8=float(np.max(np.abs(a["v.8"] - b["v.8"]))))


def plot(runs, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 8), sharex=True)
    style = {"with HPFC, 10 ms": dict(color="tab:blue"),
             "with HPFC, 1 ms": dict(color="tab:cyan", ls="--"),
             "without HPFC": dict(color="tab:red")}
    for label, t in runs.items():
        kw = style[label]
        axes[0, 0].plot(t.time, np.degrees(interarea(t)), label=label, **kw)
        for g in ("1", "3"):
            axes[0, 1].plot(t.time, t[f"omega.{g}"], lw=1 if g == "3" else 1.5, **kw)
        axes[1, 0].plot(t.time, t.P_line, **kw)
        axes[1, 1].plot(t.time, t["v.8"], **kw)
        axes[1, 1].plot(t.time, t["v.7"], lw=0.8, alpha=0.6, **kw)
    titles = ("rotor angle gen 1 - gen 3 (inter-area), deg", "rotor speeds gen 1, gen 3, pu",
              "branch 7-8 (Line_4 path): P into bus 8, pu", "bus voltages 8 (bold) and 7, pu")
    for ax, title in zip(axes.flat, titles):
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.axvspan(T_ON, T_OFF, color="grey", alpha=0.2)
    axes[0, 0].legend()
    for ax in axes[1]:
        ax.set_xlabel("time, s")
    fig.suptitle(f"Kundur two-area (ANDES), HPFC on {LINE}, fault at bus {FAULT_BUS} "
                 f"{T_ON:g}-{T_OFF:g} s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=5.0)
    p.add_argument("--out-dir", type=Path, default=REPO / "out")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    prog = not args.no_progress
    runs = {"with HPFC, 10 ms": run(args.duration, 0.01, progress=prog),
            "with HPFC, 1 ms": run(args.duration, 0.001, progress=prog),
            "without HPFC": run(args.duration, 0.01, with_hpfc=False, progress=prog)}
    macro10 = run(args.duration, 0.01, progress=prog, refresh="macro")
    args.out_dir.mkdir(parents=True, exist_ok=True)
    csv, png = args.out_dir / "andes_kundur.csv", args.out_dir / "andes_kundur.png"
    pd.concat({k: v for k, v in runs.items()}, axis=1).to_csv(csv, float_format="%.9g")
    plot(runs, png)
    for label, t in runs.items():
        n = len(t) - 1
        s = stability(t)
        print(f"{label}: {n} steps in {t.attrs['runtime_s']:.1f} s "
              f"({t.attrs['runtime_s'] / n * 1e3:.1f} ms per step); inter-area swing "
              f"{np.degrees(s['swing_early']):.2f} deg after the fault, "
              f"{np.degrees(s['swing_late']):.2f} deg in the last second (ratio "
              f"{s['decay']:.2f}); max |P_line - schedule| after clearing + 0.1 s "
              f"{s['P_err']:.4f} pu; min V8 {s['v8_min']:.3f} pu")
    d = compare(runs["with HPFC, 10 ms"], runs["with HPFC, 1 ms"])
    print("10 ms against 1 ms macro step: " + ", ".join(f"{k} {v:.2e}" for k, v in d.items()))
    d = compare(macro10, runs["with HPFC, 1 ms"])
    print("10 ms with the admittance held over the macro step (refresh='macro') against "
          "1 ms: " + ", ".join(f"{k} {v:.2e}" for k, v in d.items()))
    print(f"wrote {csv} and {png}")


if __name__ == "__main__":
    main()
