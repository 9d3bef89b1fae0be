#!/usr/bin/env python3
"""Scenario 1 of Shotorbani et al. (JOAPE 2017, section 4.1) with the hpfc FMU and fmpy.

    .venv/bin/python examples/scenario1.py [--observer] [--fmu FMU] [--out-dir DIR] [--step H]

(scripts/scenario1 builds the FMU, sets up the venv and runs this.)

Simulates FT-C, ECN-C, DFT-C and PI-C with the input table the FMU bundles
(resources/scenario1_input.csv: steps of P*, Q* at 0.1 s and 0.3 s, of the load angle at
0.5 s), centralised (observer=false) unless --observer is given, and writes

- DIR/scenario1.csv: time, P_ref, Q_ref and, per controller, P_r, Q_r, v_dc, u1_d, u1_q,
  u2_d, u2_q in columns named like `FT-C.P_r`;
- DIR/scenario1.png: P_r and Q_r against their references, a zoom on the 0.3 s step, v_dc
  and the four converter voltages for FT-C, ECN-C and PI-C (DFT-C is in the table only);

and prints the Table 4 measures (MISE, MIAE, MITAE of the P and Q errors over
metric_t_start..metric_t_end, and the control effort of each converter voltage channel)
as a Markdown table on stdout. With --observer the files are scenario1_observer.*.
"""

import argparse
import csv
import io
import sys
import zipfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DEFAULT_FMU = REPO / "target" / "fmu" / "hpfc.fmu"
INPUT_MEMBER = "resources/scenario1_input.csv"

CONTROLLERS = {"FT-C": 1, "ECN-C": 2, "DFT-C": 3, "PI-C": 4}
PLOTTED = ("FT-C", "ECN-C", "PI-C")
COLORS = {"FT-C": "tab:blue", "ECN-C": "tab:orange", "PI-C": "tab:green"}
SIGNALS = ("P_r", "Q_r", "v_dc", "u1_d", "u1_q", "u2_d", "u2_q")
MEASURES = ("MISE_P", "MIAE_P", "MITAE_P", "MISE_Q", "MIAE_Q", "MITAE_Q")
EFFORTS = ("effort_u1_d", "effort_u1_q", "effort_u2_d", "effort_u2_q")


def read_input_table(fmu):
    """The bundled input table as an fmpy structured array (first field: time)."""
    with zipfile.ZipFile(fmu) as z:
        data = z.read(INPUT_MEMBER)
    return np.genfromtxt(io.BytesIO(data), delimiter=",", names=True, dtype=np.float64)


def held(table, name, t):
    """Piecewise-constant value of a table column at times t: the last row with
    time <= t applies, so a duplicated time row is a step at that time."""
    i = np.searchsorted(table["time"], np.asarray(t) + 1e-9, side="right") - 1
    return table[name][np.clip(i, 0, len(table) - 1)]


def simulate(fmu, table, controller, observer, step, stop):
    import fmpy

    return fmpy.simulate_fmu(
        str(fmu),
        start_time=0.0,
        stop_time=stop,
        step_size=step,
        output_interval=step,
        start_values={"controller": controller, "observer": observer},
        input=table,
        output=list(SIGNALS + MEASURES + EFFORTS),
    )


def write_csv(path, time, p_ref, q_ref, results):
    columns = [("time", time), ("P_ref", p_ref), ("Q_ref", q_ref)]
    for name, r in results.items():
        columns += [(f"{name}.{s}", r[s]) for s in SIGNALS]
    data = np.column_stack([v for _, v in columns]).tolist()
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(c for c, _ in columns)
        w.writerows(data)  # floats as repr: shortest text that reads back exactly


def plot(path, time, p_ref, q_ref, results, mode):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 2, figsize=(13, 13), sharex=False)
    (ax_p, ax_q), (ax_dc, ax_zoom), (ax_u1d, ax_u1q), (ax_u2d, ax_u2q) = axes

    def curves(ax, signal, ref=None, ref_label=None, lw=1.0):
        if ref is not None:
            ax.plot(time, ref, color="black", ls="--", lw=1.2, label=ref_label, zorder=5,
                    drawstyle="steps-post")  # the value at t applies from t on
        for name in PLOTTED:
            ax.plot(time, results[name][signal], color=COLORS[name], lw=lw, label=name)

    curves(ax_p, "P_r", p_ref, "P* (P_ref)")
    ax_p.set_title("Active power at bus r")
    ax_p.set_ylabel("P_r [pu]")

    curves(ax_q, "Q_r", q_ref, "Q* (Q_ref)")
    ax_q.set_title("Reactive power at bus r")
    ax_q.set_ylabel("Q_r [pu]")

    curves(ax_dc, "v_dc")
    ax_dc.set_title("DC-link voltage")
    ax_dc.set_ylabel("v_dc [pu]")

    curves(ax_zoom, "P_r", p_ref, "P*", lw=1.4)
    ax_zoom.set_xlim(0.299, 0.312)
    window = (time >= 0.299) & (time <= 0.312)
    lo = min(results[n]["P_r"][window].min() for n in PLOTTED)
    hi = max(results[n]["P_r"][window].max() for n in PLOTTED)
    pad = 0.05 * (hi - lo)
    ax_zoom.set_ylim(lo - pad, hi + pad)
    ax_zoom.set_title("Active power, zoom on the step at t = 0.3 s")
    ax_zoom.set_ylabel("P_r [pu]")

    for ax, signal, title in ((ax_u1d, "u1_d", "VSC1 voltage u1, d axis"),
                              (ax_u1q, "u1_q", "VSC1 voltage u1, q axis"),
                              (ax_u2d, "u2_d", "VSC2 voltage u2, d axis"),
                              (ax_u2q, "u2_q", "VSC2 voltage u2, q axis")):
        curves(ax, signal)
        ax.set_title(title)
        ax.set_ylabel(f"{signal} [pu]")

    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("time [s]")
        if ax is not ax_zoom:
            ax.set_xlim(time[0], time[-1])
    ax_p.legend(loc="lower right", fontsize=9)
    ax_zoom.legend(loc="upper right", fontsize=9)
    fig.suptitle(f"HPFC scenario 1 ({mode}); +10 % plant mismatch", fontsize=14)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def markdown_table(results, mode, t_a, t_b):
    cols = ["controller"] + list(MEASURES) + list(EFFORTS)
    lines = [
        f"Scenario 1, {mode}: tracking measures over {t_a:g}..{t_b:g} s "
        "(docs/model.md section 7) and control effort (1/t_d) int u^2 dt per channel",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "|".join(["---"] + ["---:"] * (len(cols) - 1)) + "|",
    ]
    for name, r in results.items():
        cells = [name] + [f"{float(r[m][-1]):.3e}" for m in MEASURES + EFFORTS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--observer", action="store_true",
                    help="decentralised mode (observer=true); default: centralised")
    ap.add_argument("--fmu", type=Path, default=DEFAULT_FMU, help=f"default: {DEFAULT_FMU}")
    ap.add_argument("--out-dir", type=Path, default=REPO / "out", help="default: <repo>/out")
    ap.add_argument("--step", type=float, default=1e-4,
                    help="communication step = output interval in s (default 1e-4)")
    ap.add_argument("--stop", type=float, default=0.7, help="stop time in s (default 0.7)")
    args = ap.parse_args(argv)

    if not args.fmu.is_file():
        sys.exit(f"scenario1: {args.fmu} not found; build it with `cargo build --release`")
    table = read_input_table(args.fmu)
    mode = "decentralised, adaptive observer" if args.observer else "centralised"

    results = {}
    for name, code in CONTROLLERS.items():
        print(f"scenario1: simulating {name} ({mode})", file=sys.stderr)
        results[name] = simulate(args.fmu, table, code, args.observer, args.step, args.stop)

    time = results["FT-C"]["time"]
    for name, r in results.items():
        assert np.array_equal(r["time"], time), name
    p_ref = held(table, "P_ref", time)
    q_ref = held(table, "Q_ref", time)

    args.out_dir.mkdir(parents=True, exist_ok=True)
    stem = "scenario1_observer" if args.observer else "scenario1"
    csv_path = args.out_dir / f"{stem}.csv"
    png_path = args.out_dir / f"{stem}.png"
    write_csv(csv_path, time, p_ref, q_ref, results)
    plot(png_path, time, p_ref, q_ref, results, mode)
    print(f"scenario1: wrote {csv_path} and {png_path}", file=sys.stderr)

    import fmpy

    md = fmpy.read_model_description(str(args.fmu))
    starts = {v.name: v.start for v in md.modelVariables}
    print(markdown_table(results, mode, float(starts["metric_t_start"]),
                         float(starts["metric_t_end"])))


if __name__ == "__main__":
    main()
