"""hpfc_grid's co-simulation loop: what a macro step costs, part by part (issue 23).

Runs GridCoupling on IEEE 30 (one HPFC, on branch 1-2 as in examples/ieee30), case118 and
case300 (three HPFCs each, on the most loaded meshed lines) with both power flows,
"pandapower" (pandapower.runpp every step, its own Newton) and "lightsim2grid"
(lightsim2grid's Newton on pandapower's Ybus between changes of the net), 10 ms macro
steps, a hook that moves one load every step (as a profile would). Prints Markdown tables:
ms per macro step and its parts (FMU = the bank's step through fmpy, power flow = change
check + solve + results, user = hook and sample, glue = the rest of the loop), the glue's
share, how much faster than real time, and the targets as met / not met.

    .venv/bin/python benches/grid_bench.py [--duration 2] [--old-src DIR] [--plants]

--old-src DIR: also time IEEE 30 with the hpfc_grid package found in DIR (e.g. an export of
an earlier commit's python/hpfc_grid/src with the FMU in hpfc_grid/data/), for the ratio to
that loop. --plants: also measure the steady offsets of plant="nominal" and "paper".
"""

import argparse
import os
import subprocess
import sys
import time

import numpy as np

MACRO_STEP = 0.01
TARGET_REAL_TIME = 10.0  # IEEE 30, one HPFC: at least 10x faster than real time
TARGET_GLUE = 0.10  # the glue at most 10 % of a step


def verdict(met):
    return "met" if met else "**not met**"


def pick_lines(net, n):
    """n in-service lines, most loaded first, whose both buses stay meshed without them
    and share a voltage level; with their plain flows into the to-bus (pu)."""
    import pandapower as pp

    pp.runpp(net, numba=False)
    degree = {}
    for table in ("line", "trafo"):
        for _, r in net[table].iterrows():
            if r.in_service:
                for b in ((r.from_bus, r.to_bus) if table == "line" else (r.hv_bus, r.lv_bus)):
                    degree[int(b)] = degree.get(int(b), 0) + 1
    chosen, used = [], set()
    for i in net.res_line.p_from_mw.abs().sort_values(ascending=False).index:
        r = net.line.loc[i]
        f, t = int(r.from_bus), int(r.to_bus)
        if not r.in_service or net.bus.vn_kv[f] != net.bus.vn_kv[t] or f in used or t in used:
            continue
        if degree[f] < 3 or degree[t] < 3:
            continue
        chosen.append((int(i), -net.res_line.p_to_mw[i] / 100, -net.res_line.q_to_mvar[i] / 100))
        used.update((f, t))
        if len(chosen) == n:
            break
    return chosen


def case(name):
    import pandapower.networks as pn

    return {"IEEE 30": pn.case_ieee30, "case118": pn.case118, "case300": pn.case300}[name]()


def run_case(name, n_hpfc, power_flow, duration):
    from hpfc_grid.pandapower import GridCoupling

    net = case(name)
    lines = [(0, 1.722, -0.326)] if name == "IEEE 30" else pick_lines(case(name), n_hpfc)
    c = GridCoupling(net, MACRO_STEP, power_flow=power_flow)
    for k, (line, P, Q) in enumerate(lines):
        c.add_hpfc(line, P, Q, name=f"h{k}")
    load = int(net.load.index[0])
    p0 = float(net.load.p_mw[load])

    def hook(cp, t):
        cp.net.load.at[load, "p_mw"] = p0 * (1 + 0.05 * np.sin(2 * np.pi * t))

    table = c.run(duration, hook=hook)
    tm = c.timing
    per = {k: tm[k] / tm["steps"] * 1e3 for k in ("loop", "fmu", "power_flow", "user", "glue")}
    held = max(float(np.max(np.abs(table[f"h{k}.P_r"].iloc[-20:] - P)))
               for k, (_, P, _) in enumerate(lines))
    return dict(per, hpfcs=len(lines), full=c.full_power_flows, held=held)


OLD_SNIPPET = """
import time, numpy as np, pandapower.networks as pn
from hpfc_grid.pandapower import GridCoupling
net = pn.case_ieee30()
c = GridCoupling(net, 0.01)
c.add_hpfc(0, 1.722, -0.326, name="h0")
load = int(net.load.index[0]); p0 = float(net.load.p_mw[load])
def hook(cp, t):
    cp.net.load.at[load, "p_mw"] = p0 * (1 + 0.05 * np.sin(2 * np.pi * t))
c.run({duration}, hook=hook)
print(c.runtime_s / round({duration} / 0.01) * 1e3)
"""


def old_loop(src, duration):
    env = dict(os.environ, PYTHONPATH=src)
    out = subprocess.run([sys.executable, "-c", OLD_SNIPPET.format(duration=duration)],
                         capture_output=True, text=True, env=env, check=True, timeout=1200)
    return float(out.stdout.split()[-1])


def plants():
    import pandapower as pp
    import pandapower.networks as pn

    from hpfc_grid.pandapower import GridCoupling

    net = pn.case14()
    pp.runpp(net, numba=False)
    P, Q = -net.res_line.p_to_mw[3] / 100, -net.res_line.q_to_mvar[3] / 100
    print("#### Steady offsets of the two plants (case14, line 3, FT-C, 10 ms, at 1 s)\n")
    print("| plant | abs(P_r - P_ref) (pu) | abs(Q_r - Q_ref) (pu) |\n|---|---:|---:|")
    for plant in ("nominal", "paper"):
        c = GridCoupling(pn.case14(), MACRO_STEP, plant=plant)
        c.add_hpfc(3, P, Q, name="a")
        t = c.run(1.0)
        print(f"| {plant} | {abs(t['a.P_r'].iloc[-1] - P):.2e} | {abs(t['a.Q_r'].iloc[-1] - Q):.2e} |")
    print()


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=2.0, help="simulated s per run")
    p.add_argument("--old-src", default=None)
    p.add_argument("--plants", action="store_true")
    args = p.parse_args(argv)
    print(f"- machine: {os.cpu_count()} CPUs, load average at start "
          f"{' '.join(open('/proc/loadavg').read().split()[:3])}; {args.duration:g} s "
          f"simulated per run, macro step {MACRO_STEP * 1e3:g} ms\n")
    if args.plants:
        plants()
    rows = []
    for name, n in (("IEEE 30", 1), ("case118", 3), ("case300", 3)):
        for pf in ("pandapower", "lightsim2grid"):
            rows.append((name, pf, run_case(name, n, pf, args.duration)))
    print("#### A macro step, part by part (ms per step)\n")
    print("| grid | HPFCs | power flow | step | FMU | power flow | user | glue | glue share "
          "| x real time | full power flows | max abs(P_r - P_ref), last 0.2 s |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, pf, r in rows:
        print(f"| {name} | {r['hpfcs']} | {pf} | {r['loop']:.3f} | {r['fmu']:.3f} | "
              f"{r['power_flow']:.3f} | {r['user']:.3f} | {r['glue']:.3f} | "
              f"{r['glue'] / r['loop']:.1%} | {MACRO_STEP * 1e3 / r['loop']:.1f} | {r['full']} | "
              f"{r['held']:.1e} |")
    print()
    fast = {name: r for name, pf, r in rows if pf == "lightsim2grid"}
    slow = {name: r for name, pf, r in rows if pf == "pandapower"}
    print("| grid | lightsim2grid faster than pandapower's Newton (whole step) |\n|---|---:|")
    for name in fast:
        print(f"| {name} | {slow[name]['loop'] / fast[name]['loop']:.1f}x |")
    print()
    ieee = fast["IEEE 30"]
    print("#### Targets\n\n| target | this run | |\n|---|---|---|")
    rt = MACRO_STEP * 1e3 / ieee["loop"]
    print(f"| IEEE 30, one HPFC, 10 ms steps: >= {TARGET_REAL_TIME:g}x faster than real time "
          f"| {rt:.1f}x ({ieee['loop']:.3f} ms per step, lightsim2grid) | "
          f"{verdict(rt >= TARGET_REAL_TIME)} |")
    worst = max((r["glue"] / r["loop"], name, pf) for name, pf, r in rows)
    print(f"| glue <= {TARGET_GLUE:.0%} of a step (every row) | worst {worst[0]:.1%} "
          f"({worst[1]}, {worst[2]}) | {verdict(worst[0] <= TARGET_GLUE)} |")
    if args.old_src:
        old = old_loop(args.old_src, args.duration)
        print(f"| (ratio) IEEE 30 step, the loop before issue 23 / this one (lightsim2grid) "
              f"| {old:.3f} ms / {ieee['loop']:.3f} ms = {old / ieee['loop']:.1f}x | |")
        print(f"| (ratio) the same, this loop with pandapower's Newton | {old:.3f} ms / "
              f"{slow['IEEE 30']['loop']:.3f} ms = {old / slow['IEEE 30']['loop']:.1f}x | |")
    print(f"\n- load average at the end {' '.join(open('/proc/loadavg').read().split()[:3])}")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"- benchmark wall time {time.perf_counter() - t0:.0f} s")
