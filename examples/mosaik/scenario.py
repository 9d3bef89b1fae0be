#!/usr/bin/env python3
"""mosaik 3 scenario: the IEEE 30-bus grid (mosaik-pandapower-2), the wind farm from a CSV
(mosaik-csv) and the HPFC (hpfc_grid.mosaik) on branch 1-2, in 10 ms steps.

    .venv/bin/python examples/mosaik/scenario.py [--duration 5] [--macro-step 0.01] [--out-dir out]

It also runs the same study with hpfc_grid's own pandapower loop and prints how far the two
agree; writes DIR/mosaik_ieee30.csv and DIR/mosaik_ieee30.png. See README.md here.
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO / "examples" / "ieee30"))

import ieee30  # noqa: E402  (wind profile, schedule, bus and line numbers)

SIM_START = "2020-01-01 00:00:00"
TIME_RESOLUTION = 0.001  # s per mosaik time unit


def write_wind_csv(path, wind, duration, macro_step):
    """The wind profile sampled at the macro steps, in mosaik-csv's format (the model name,
    then a header of the Bus attributes it feeds). mosaik-csv holds a value until the next
    row, so sampling at the steps gives the grid the same wind(t_k) as the package loop."""
    n = round(duration / macro_step)
    t = np.arange(n + 1) * macro_step
    stamps = pd.Timestamp(SIM_START) + pd.to_timedelta(np.round(t * 1e3), unit="ms")
    table = pd.DataFrame({"Date": stamps.strftime("%Y-%m-%d %H:%M:%S.%f"),
                          "P_gen[MW]": [wind.at(x) for x in t],
                          "Q_gen[MVar]": ieee30.WIND_Q_MVAR})
    with open(path, "w") as f:
        f.write("Wind\n")
        table.to_csv(f, index=False, float_format="%.17g")


def grid_json(path):
    """case_ieee30 with branch 1-2 out of service, as pandapower JSON: mosaik-pandapower-2's
    `network_function="case_ieee30"` loads the case but cannot take a line out of service
    (its Line entities cannot be switched), its `json` source can load this one."""
    import pandapower as pp
    import pandapower.networks as pn

    net = pn.case_ieee30()
    net.line.loc[ieee30.HPFC_LINE, "in_service"] = False
    pp.to_json(net, str(path))


def run(duration=1.5, macro_step=0.01, wind=None, P_ref=ieee30.P_SCHEDULE,
        Q_ref=ieee30.Q_SCHEDULE, fmu_path=None, progress=False, workdir=None):
    """The mosaik co-simulation; a DataFrame with time and P_s, Q_s, P_r, Q_r (pu), the
    bus-1 and bus-2 voltages (vm_1, va_1, vm_2, va_2, pu and deg), one row per step."""
    import mosaik
    import pandapower.networks as pn

    from hpfc_grid.mosaik import Recorder, consistent_start
    from hpfc_grid.pandapower import line_impedance_pu

    wind = wind or ieee30.WindProfile.load()
    step = round(macro_step / TIME_RESOLUTION)
    if abs(step * TIME_RESOLUTION - macro_step) > 1e-12:
        raise ValueError(f"macro step {macro_step} s is not a multiple of {TIME_RESOLUTION} s")
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        csv, net_json = Path(tmp) / "wind.csv", Path(tmp) / "ieee30.json"
        write_wind_csv(csv, wind, duration, macro_step)
        grid_json(net_json)
        r, x, _ = line_impedance_pu(pn.case_ieee30(), ieee30.HPFC_LINE)

        # The t = 0 bus voltages of the package loop's consistent start (same grid, wind(0)).
        start_net = pn.case_ieee30()
        import pandapower as pp

        wind_sgen = pp.create_sgen(start_net, ieee30.WIND_BUS, p_mw=wind.at(0.0),
                                   q_mvar=ieee30.WIND_Q_MVAR)
        assert wind_sgen is not None
        init_s, init_r = consistent_start(start_net, ieee30.HPFC_LINE, P_ref, Q_ref,
                                          fmu_path=fmu_path)

        sim_config = {
            "Grid": {"python": "mosaik_components.pandapower:Simulator"},
            "CSV": {"python": "mosaik_csv:CSV"},
            "HPFC": {"python": "hpfc_grid.mosaik:HpfcSimulator"},
            "Recorder": {"python": "hpfc_grid.mosaik:Recorder"},
        }
        # configure_logging=False: mosaik's default redirects Python's warnings into its
        # logger for the rest of the process (and broke a later pytest module that way)
        world = mosaik.World(sim_config, time_resolution=TIME_RESOLUTION,
                             configure_logging=False, skip_greetings=not progress)
        grid_sim = world.start("Grid", step_size=step)
        csv_sim = world.start("CSV", sim_start=SIM_START, datafile=str(csv))
        hpfc_sim = world.start("HPFC", step_size=step, fmu_path=fmu_path)
        rec_sim = world.start("Recorder", step_size=step)

        grid = grid_sim.Grid(json=str(net_json))
        buses = {e.eid: e for e in grid.children if e.type == "Bus"}
        bus_s, bus_r = buses[f"Bus-{ieee30.BUS_S}"], buses[f"Bus-{ieee30.BUS_R}"]
        bus_w = buses[f"Bus-{ieee30.WIND_BUS}"]
        wind_ent = csv_sim.Wind.create(1)[0]
        hpfc = hpfc_sim.HPFC(r_pu=r, x_pu=x, P_ref=P_ref, Q_ref=Q_ref)
        rec = rec_sim.Recorder()

        world.connect(wind_ent, bus_w, "P_gen[MW]", "Q_gen[MVar]")
        # HPFC -> grid at the same time; grid -> HPFC one step later (the one-step lag).
        world.connect(hpfc, bus_s, ("P_s[MW]", "P_load[MW]"), ("Q_s[MVar]", "Q_load[MVar]"))
        world.connect(hpfc, bus_r, ("P_r[MW]", "P_gen[MW]"), ("Q_r[MVar]", "Q_gen[MVar]"))
        world.connect(bus_s, hpfc, ("Vm[pu]", "Vm_s[pu]"), ("Va[deg]", "Va_s[deg]"),
                      time_shifted=True, initial_data=init_s)
        world.connect(bus_r, hpfc, ("Vm[pu]", "Vm_r[pu]"), ("Va[deg]", "Va_r[deg]"),
                      time_shifted=True, initial_data=init_r)
        world.connect(hpfc, rec, "P_s", "Q_s", "P_r", "Q_r", "v_dc")
        world.connect(bus_s, rec, "Vm[pu]", "Va[deg]")
        world.connect(bus_r, rec, "Vm[pu]", "Va[deg]")

        started = time.perf_counter()
        world.run(until=round(duration / TIME_RESOLUTION) + 1, print_progress=progress)
        runtime = time.perf_counter() - started
    rows = pd.DataFrame(Recorder.rows[rec.sid])
    e, s, q = hpfc.eid, bus_s.eid, bus_r.eid
    table = pd.DataFrame({
        "time": rows.time, "P_s": rows[f"{e}.P_s"], "Q_s": rows[f"{e}.Q_s"],
        "P_r": rows[f"{e}.P_r"], "Q_r": rows[f"{e}.Q_r"], "v_dc": rows[f"{e}.v_dc"],
        "vm_1": rows[f"{s}.Vm[pu]"], "va_1": rows[f"{s}.Va[deg]"],
        "vm_2": rows[f"{q}.Vm[pu]"], "va_2": rows[f"{q}.Va[deg]"]})
    table.attrs["runtime_s"] = runtime
    return table


def run_package_loop(duration=1.5, macro_step=0.01, wind=None, P_ref=ieee30.P_SCHEDULE,
                     Q_ref=ieee30.Q_SCHEDULE, fmu_path=None, progress=False):
    """The same study through hpfc_grid.pandapower.GridCoupling, in run()'s columns."""
    import pandapower as pp
    import pandapower.networks as pn

    from hpfc_grid.pandapower import GridCoupling

    wind = wind or ieee30.WindProfile.load()
    net = pn.case_ieee30()
    sgen = pp.create_sgen(net, ieee30.WIND_BUS, p_mw=0.0, q_mvar=ieee30.WIND_Q_MVAR)
    coupling = GridCoupling(net, macro_step, fmu_path=fmu_path)
    coupling.add_hpfc(ieee30.HPFC_LINE, P_ref, Q_ref, name="hpfc")

    def hook(c, t):
        c.net.sgen.loc[sgen, "p_mw"] = wind.at(t)

    def sample(c):
        res = c.net.res_bus
        return {"vm_1": res.vm_pu[ieee30.BUS_S], "va_1": res.va_degree[ieee30.BUS_S],
                "vm_2": res.vm_pu[ieee30.BUS_R], "va_2": res.va_degree[ieee30.BUS_R]}

    t = coupling.run(duration, hook=hook, sample=sample, progress=progress)
    table = pd.DataFrame({"time": t.time, **{k: t[f"hpfc.{k}"] for k in
                                             ("P_s", "Q_s", "P_r", "Q_r", "v_dc")},
                          **{k: t[k] for k in ("vm_1", "va_1", "vm_2", "va_2")}})
    table.attrs["runtime_s"] = coupling.runtime_s
    return table


def deviation(a, b):
    """Largest |a - b| per column (angles in deg, the rest pu) over the common rows."""
    if len(a) != len(b) or np.max(np.abs(a.time.to_numpy() - b.time.to_numpy())) > 1e-9:
        raise ValueError("the two runs have different time grids")
    return {c: float(np.max(np.abs(a[c].to_numpy() - b[c].to_numpy())))
            for c in a.columns if c != "time"}


def plot(mos, pkg, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for ax, col, title in zip(axes.flat, ("P_r", "Q_r", "P_s", "va_2"),
                              ("P_r into bus 2, pu", "Q_r into bus 2, pu",
                               "P_s drawn from bus 1, pu", "bus 2 angle, deg")):
        ax.plot(mos.time, mos[col], label="mosaik", lw=2)
        ax.plot(pkg.time, pkg[col], "--", label="hpfc_grid loop", lw=1)
        ax.set_title(title)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time, s")
    axes[0, 0].legend()
    fig.suptitle("IEEE 30-bus in mosaik (mosaik-pandapower-2, mosaik-csv) with the HPFC on branch 1-2")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=5.0)
    p.add_argument("--macro-step", type=float, default=0.01)
    p.add_argument("--out-dir", type=Path, default=REPO / "out")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    mos = run(args.duration, args.macro_step, progress=not args.no_progress)
    pkg = run_package_loop(args.duration, args.macro_step, progress=not args.no_progress)
    dev = deviation(mos, pkg)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    csv, png = args.out_dir / "mosaik_ieee30.csv", args.out_dir / "mosaik_ieee30.png"
    mos.to_csv(csv, index=False, float_format="%.12g")
    plot(mos, pkg, png)
    n = len(mos) - 1
    print(f"mosaik: {n} steps in {mos.attrs['runtime_s']:.2f} s "
          f"({mos.attrs['runtime_s'] / n * 1e3:.2f} ms per step); hpfc_grid loop: "
          f"{pkg.attrs['runtime_s']:.2f} s ({pkg.attrs['runtime_s'] / n * 1e3:.2f} ms per step)")
    print("largest deviation mosaik - hpfc_grid loop: " +
          ", ".join(f"{k} {v:.2e}" for k, v in dev.items()))
    print(f"wrote {csv} and {png}")


if __name__ == "__main__":
    main()
