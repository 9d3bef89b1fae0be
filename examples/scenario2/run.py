#!/usr/bin/env python3
"""Scenario 2 (paper 4.2): the HPFC in the two-bus network through a three-phase fault.

    .venv/bin/python examples/scenario2/run.py [--model 1 2] [--mode centralised decentralised]
        [--controller FT-C ...] [--fault paper deep] [--macro-step 1e-4] [--stop 0.4]
        [--injection current|power] [--fmu FMU] [--out-dir DIR] [--no-progress]

(scripts/scenario2 builds the FMU, sets up the venv and runs this.) Every combination of
the converter models, modes, controllers and faults given is one co-simulation
(master.py; the network is network.py). Writes

- DIR/scenario2.csv: one row per recorded point and run (long format, 8 significant
  digits): the run's settings (converter_model, observer, controller, fault_name), time,
  the fault status and the FMU's voltage inputs held over the step that ends there,
  Vm_mag (the fault point), the FMU's outputs;
- DIR/scenario2_fig8_voltage.png ... scenario2_fig11_i_sh2.png and scenario2_power.png: the
  paper's Figs. 8-11 (terminal voltage, DC link, VSC2 leg voltages over one cycle of the
  fault, VSC2 phase currents) and P_r, Q_r;

and prints the ride-through figures (and the THD of the VSC2 and line currents) as a
Markdown table. converter_model 2 needs an FMU that has it; without it the switching
runs are reported as not available.
"""

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from examples.scenario2 import master as m  # noqa: E402
from examples.scenario2 import network as nw  # noqa: E402

FAULTS = {"paper": nw.paper_fault, "deep": nw.deep_fault}
# Sampled every fine_interval: two cycles before the fault and the last two of the fault.
FINE_WINDOWS = ((0.16, 0.20), (0.26, 0.30))
FIG10_CYCLE = (0.26, 0.28)
THD_WINDOWS = {"pre-fault": (0.16, 0.20), "fault": (0.26, 0.30)}
IEEE519_LIMIT = 0.05


def simulate_all(models, modes, controllers, faults, args, log=print):
    runs = []
    variables = m.fmu_variables(args.fmu)
    for model in models:
        if model != 1 and "converter_model" not in variables:
            log(f"scenario2: converter_model {model} not available in {args.fmu} (the FMU has "
                "no parameter converter_model); skipped")
            continue
        for fault_key in faults:
            fault = FAULTS[fault_key]()
            for mode in modes:
                for ctrl in controllers:
                    r = m.run(converter_model=model, observer=m.MODES[mode],
                              controller=m.CONTROLLERS[ctrl], fault=fault, stop=args.stop,
                              macro_step=args.macro_step, injection=args.injection,
                              fmu_path=args.fmu, fine_windows=FINE_WINDOWS,
                              fine_interval=args.fine_interval, progress=not args.no_progress,
                              start_values=args.start_values,
                              protections=not args.no_protections)
                    r.extra["fault_key"] = fault_key
                    status = "ok" if r.ok else f"ERROR: {r.error}"
                    log(f"scenario2: {r.label()}: {r.runtime_s:.2f} s, {r.steps} FMU steps, {status}")
                    runs.append(r)
    return runs


def write_csv(path, runs):
    frames = []
    for r in runs:
        s = r.settings
        f = r.table.copy()
        f.insert(0, "fault_name", s["fault_name"])
        f.insert(0, "controller", m._name(s["controller"]))
        f.insert(0, "observer", int(s["observer"]))
        f.insert(0, "converter_model", s["converter_model"])
        frames.append(f)
    # 8 significant digits: the runs are tens of thousands of rows of some 70 signals
    pd.concat(frames, ignore_index=True).to_csv(path, index=False, float_format="%.8g")


def thd_figures(r):
    """THD of i_sh2_a and i_a (and phases b, c) in the THD windows (None if not sampled)."""
    out = {}
    for wname, (a, b) in THD_WINDOWS.items():
        if r.table["time"].iloc[-1] < b - 1e-9:
            continue
        for sig in ("i_sh2", "i"):
            vals = []
            for p in "abc":
                x, dt = m.window_samples(r, f"{sig}_{p}", a, b)
                vals.append(m.thd(x, dt, max_harmonic=50))
            full = m.thd(*m.window_samples(r, f"{sig}_a", a, b))
            out[(wname, sig)] = (max(vals), full)
    return out


def markdown(runs):
    head = ["model", "mode", "controller", "fault", "R_f [pu]", "run", "|v_s|, |v_r| in fault",
            "v_dc min..max", "P_pre, Q_pre", "P restored", "Q restored", "THD i_sh2 / i (fault, h<=50)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    for r in runs:
        s, rt = r.settings, m.ride_through(r)
        run_txt = "ok" if r.ok else f"error at {rt['t_end']:.4f} s"
        volt = (f"{rt['v_s_fault']:.3f}, {rt['v_r_fault']:.3f}" if "v_s_fault" in rt else "-")
        pre = f"{rt.get('P_pre', math.nan):.4f}, {rt.get('Q_pre', math.nan):.4f}"
        thd_txt = "-"
        if s["converter_model"] != 1 and r.ok:
            t = thd_figures(r)
            if ("fault", "i_sh2") in t:
                thd_txt = f"{100 * t[('fault', 'i_sh2')][0]:.2f} % / {100 * t[('fault', 'i')][0]:.2f} %"
        lines.append("| " + " | ".join([
            m.CONVERTER_MODELS[s["converter_model"]], "decentralised" if s["observer"] else "centralised",
            m._name(s["controller"]), s["fault_name"], f"{s['R_f']:.4f}", run_txt, volt,
            f"{rt['vdc_min']:.3f}..{rt['vdc_max']:.3f}", pre, _ms(rt["t_restore_P"]),
            _ms(rt["t_restore_Q"]), thd_txt]) + " |")
    errors = [f"- {r.label()}: {r.error}" for r in runs if not r.ok]
    return "\n".join(lines + ([""] + errors if errors else []))


def _ms(x):
    return "not restored" if not math.isfinite(x) else f"{1e3 * x:.1f} ms"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=int, nargs="+", choices=(1, 2), default=[1, 2],
                    help="converter_model: 1 average, 2 three-level NPC (default both)")
    ap.add_argument("--mode", nargs="+", choices=tuple(m.MODES), default=list(m.MODES))
    ap.add_argument("--controller", nargs="+", choices=tuple(m.CONTROLLERS), default=["FT-C"])
    ap.add_argument("--fault", nargs="+", choices=tuple(FAULTS), default=list(FAULTS))
    ap.add_argument("--macro-step", type=float, default=1e-4, help="communication step, s")
    ap.add_argument("--fine-interval", type=float, default=1e-5,
                    help="sampling inside the fine windows (Figs. 10-11, THD), s")
    ap.add_argument("--stop", type=float, default=0.4, help="stop time, s (default 0.4)")
    ap.add_argument("--injection", choices=("current", "power"), default="current",
                    help="how the network sees the HPFC (network.py); default current")
    ap.add_argument("--no-protections", action="store_true",
                    help="run at the FMU's defaults, without scenario 2's ride-through protections "
                         "(master.PROTECTIONS: i_max, u_max, v_dc_min, v_chopper)")
    ap.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                    help="an FMU start value for every run, e.g. --set i_max=1.2 (repeatable)")
    ap.add_argument("--fmu", type=Path, default=m.FMU_PATH)
    ap.add_argument("--out-dir", type=Path, default=m.REPO / "out")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    args.start_values = {}
    for item in args.set:
        name, _, value = item.partition("=")
        if not value:
            ap.error(f"--set {item}: expected NAME=VALUE")
        try:
            args.start_values[name] = float(value)
        except ValueError:
            args.start_values[name] = value
    if not args.fmu.is_file():
        sys.exit(f"scenario2: {args.fmu} not found; build it with `cargo build --release`")

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    log(f"scenario2: network {nw.scenario_data().describe()}")
    runs = simulate_all(args.model, args.mode, args.controller, args.fault, args, log)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = args.out_dir / "scenario2.csv"
    write_csv(csv_path, runs)
    from examples.scenario2 import figures

    written = figures.all_figures(args.out_dir, runs, fig10_cycle=FIG10_CYCLE)
    log(f"scenario2: wrote {csv_path} and {', '.join(p.name for p in written)}")
    print(markdown(runs))


if __name__ == "__main__":
    main()
