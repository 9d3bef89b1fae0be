#!/usr/bin/env python3
"""IEEE 30-bus grid with the HPFC on branch 1-2 and a wind farm (paper section 4.4).

    .venv/bin/python examples/ieee30/run.py [--observer] [--macro-step 0.01] [--duration 5]
        [--controller 1] [--fmu FMU] [--wind-csv CSV] [--out-dir DIR] [--line-z-scale 1.5]

Runs the pandapower master with the FMU (centralised unless --observer) and the same grid
without the HPFC (the original branch 1-2 in service) under the wind profile, and writes

- DIR/ieee30.csv: one row per macro step; `time`, `wind_p`, `P_ref`, `Q_ref`, then the
  grid columns of ieee30.GRID_COLUMNS as `hpfc.<col>` and `plain.<col>` and the FMU's
  `hpfc.v_dc`, currents; everything in pu on 100 MVA, angles in degrees;
- DIR/ieee30.png: the branch 1-2 flow (P and Q into bus 2) against the schedule, the wind
  power, the slack generation and the flows of branches 1-3 and 2-4, with and without
  the HPFC;

and prints a summary. With --observer the files are ieee30_observer.*. DIR defaults to
<repo>/out. See README.md next to this file for the coupling scheme.
"""

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import ieee30 as m  # noqa: E402


def combined_table(hpfc, plain):
    a, b = hpfc.table, plain.table
    out = a[["time", "wind_p"]].copy()
    out["P_ref"] = hpfc.settings["P_ref"]
    out["Q_ref"] = hpfc.settings["Q_ref"]
    for col in a.columns[2:]:
        out[f"hpfc.{col}"] = a[col].to_numpy()
    for col in b.columns[2:]:
        out[f"plain.{col}"] = b[col].to_numpy()
    return out


def plot(hpfc, plain, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, b = hpfc.table, plain.table
    P_ref, Q_ref = hpfc.settings["P_ref"], hpfc.settings["Q_ref"]
    fig, axes = plt.subplots(3, 2, figsize=(12, 10), sharex=True)
    with_kw = dict(color="tab:blue", label="with HPFC")
    without_kw = dict(color="tab:red", label="without HPFC (branch 1-2 in service)")
    sched_kw = dict(color="black", ls="--", lw=1, label="schedule")

    ax = axes[0, 0]
    ax.plot(a.time, a.P_12, **with_kw)
    ax.plot(b.time, b.P_12, **without_kw)
    ax.axhline(P_ref, **sched_kw)
    ax.set_title("branch 1-2: P delivered into bus 2")
    ax = axes[0, 1]
    ax.plot(a.time, a.Q_12, **with_kw)
    ax.plot(b.time, b.Q_12, **without_kw)
    ax.axhline(Q_ref, **sched_kw)
    ax.set_title("branch 1-2: Q delivered into bus 2")
    ax = axes[1, 0]
    ax.plot(a.time, a.wind_p * m.S_BASE_MVA, color="tab:green")
    ax.set_title(f"wind farm at bus {m.WIND_BUS + 1}: P (Q = {m.WIND_Q_MVAR} Mvar)")
    ax.set_ylabel("MW")
    ax = axes[1, 1]
    ax.plot(a.time, a.slack_p, **with_kw)
    ax.plot(b.time, b.slack_p, **without_kw)
    ax.set_title("slack generation at bus 1: P")
    for ax, name in zip(axes[2], m.NEIGHBOURS):
        col = f"p_{name.replace('-', '_')}"
        ax.plot(a.time, a[col], **with_kw)
        ax.plot(b.time, b[col], **without_kw)
        ax.set_title(f"branch {name}: P at bus {name.split('-')[0]}")
        ax.set_xlabel("time (s)")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        if ax is not axes[1, 0]:
            ax.set_ylabel("pu (100 MVA)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.suptitle(title)
    fig.legend(handles, labels, loc="upper center", ncol=3, bbox_to_anchor=(0.5, 0.965))
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def print_summary(hpfc, plain, total_s):
    s = m.summary(hpfc, plain)
    st = hpfc.settings
    mode = "decentralised (observer)" if st["observer"] else "centralised (v_r measured)"
    loss = m.losses(hpfc)
    pct = 100.0
    print(f"IEEE 30-bus + HPFC on branch 1-2, controller {st['controller']}, {mode}")
    print(f"  {st['duration']:g} s in macro steps of {st['macro_step'] * 1e3:g} ms "
          f"(FMU solver step {st['solver_step'] * 1e6:g} us); line R = {st['R_line']:.4f}, "
          f"X = {st['X_line']:.4f} pu")
    print(f"  wind farm at bus {m.WIND_BUS + 1}: {s['wind_min'] * pct:.1f} .. "
          f"{s['wind_max'] * pct:.1f} MW")
    print(f"  schedule P_ref = {st['P_ref']:.3f}, Q_ref = {st['Q_ref']:.3f} pu; after "
          f"{m.SETTLE_S * 1e3:g} ms: max |P_r - P_ref| = {s['P_err_rel'] * 100:.3f} % of "
          f"P_ref, max |Q_r - Q_ref| = {s['Q_err']:.4f} pu")
    print(f"  without the HPFC the branch carries {s['plain_P_min']:.3f} .. "
          f"{s['plain_P_max']:.3f} pu (peak to peak {s['plain_P_move_rel'] * 100:.1f} % of "
          f"its t = 0 flow)")
    print(f"  slack P range: {s['slack_range_hpfc']:.3f} pu with, "
          f"{s['slack_range_plain']:.3f} pu without the HPFC")
    print(f"  HPFC losses P_s - P_r at the end: {loss['total']:.4f} pu (line "
          f"{loss['line']:.4f}, VSC1 {loss['vsc1']:.4f}, VSC2 {loss['vsc2']:.4f}, rest "
          f"{loss['rest']:.1e}); v_dc {s['v_dc_min']:.4f} .. {s['v_dc_max']:.4f} pu")
    print(f"  runtime: coupled {hpfc.runtime_s:.1f} s, without HPFC {plain.runtime_s:.1f} s, "
          f"total {total_s:.1f} s")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--observer", action="store_true",
                   help="decentralised mode (adaptive observer); default: centralised")
    p.add_argument("--macro-step", type=float, default=0.01, help="coupling step, s")
    p.add_argument("--duration", type=float, default=5.0, help="simulated time, s")
    p.add_argument("--controller", type=int, default=1, choices=(1, 2, 3, 4),
                   help="1 FT-C, 2 ECN-C, 3 DFT-C, 4 PI-C")
    p.add_argument("--fmu", type=Path, default=m.FMU_PATH)
    p.add_argument("--wind-csv", type=Path, default=m.WIND_CSV)
    p.add_argument("--out-dir", type=Path, default=m.REPO / "out")
    p.add_argument("--line-z-scale", type=float, default=m.PU_CURRENT_BASE_RATIO,
                   help="factor on the branch R, X given to the FMU (default 1.5, README: current base)")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    if not args.fmu.is_file():
        p.error(f"{args.fmu} not found; build it with `cargo build --release`")

    started = time.perf_counter()
    wind = m.WindProfile.load(args.wind_csv)
    hpfc = m.run_with_hpfc(args.duration, args.macro_step, wind=wind,
                           observer=args.observer, controller=args.controller,
                           fmu_path=args.fmu, line_z_scale=args.line_z_scale,
                           progress=not args.no_progress)
    plain = m.run_without_hpfc(args.duration, args.macro_step, wind=wind,
                               progress=not args.no_progress)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    stem = "ieee30_observer" if args.observer else "ieee30"
    csv_path, png_path = args.out_dir / f"{stem}.csv", args.out_dir / f"{stem}.png"
    combined_table(hpfc, plain).to_csv(csv_path, index=False, float_format="%.9g")
    mode = "decentralised" if args.observer else "centralised"
    plot(hpfc, plain, png_path,
         f"IEEE 30-bus, HPFC on branch 1-2 ({mode}, macro step "
         f"{args.macro_step * 1e3:g} ms) and wind farm at bus {m.WIND_BUS + 1}")
    print_summary(hpfc, plain, time.perf_counter() - started)
    print(f"  wrote {csv_path} and {png_path}")


if __name__ == "__main__":
    main()
