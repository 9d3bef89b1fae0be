#!/usr/bin/env python3
"""The grid federate: IEEE 30-bus (pandapower) with the wind farm, the HPFC on branch 1-2
running in an HPFC federate (`python -m hpfc_grid.helics hpfc --name hpfc ...`).

    .venv/bin/python examples/helics/grid_federate.py --broker-address tcp://HOST:PORT
        [--interface tcp://127.0.0.1] [--duration 5] [--macro-step 0.01] [--out table.csv]

It is `hpfc_grid.pandapower.GridCoupling` with a `HelicsBank` in place of the in-process
FMUs: the same loop, so the federation reproduces the single-process run.
"""

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "examples" / "ieee30"))

import ieee30  # noqa: E402


def coupling(bank=None, macro_step=0.01, fmu_path=None, wind=None):
    """The IEEE 30-bus coupling of this study (bank None: the FMU in this process), with
    its wind hook and its sample function."""
    import pandapower as pp
    import pandapower.networks as pn

    from hpfc_grid.pandapower import GridCoupling

    wind = wind or ieee30.WindProfile.load()
    net = pn.case_ieee30()
    sgen = pp.create_sgen(net, ieee30.WIND_BUS, p_mw=0.0, q_mvar=ieee30.WIND_Q_MVAR)
    c = GridCoupling(net, macro_step, fmu_path=fmu_path, bank=bank)
    c.add_hpfc(ieee30.HPFC_LINE, ieee30.P_SCHEDULE, ieee30.Q_SCHEDULE, name="hpfc")

    def hook(cp, t):
        cp.net.sgen.loc[sgen, "p_mw"] = wind.at(t)

    def sample(cp):
        res = cp.net.res_bus
        return {"vm_2": res.vm_pu[ieee30.BUS_R], "va_2": res.va_degree[ieee30.BUS_R],
                "wind_p": wind.at(cp.time) / 100.0}

    return c, hook, sample


def main(argv=None):
    from hpfc_grid.helics import (DEFAULT_START_TIMEOUT_S, DEFAULT_TIMEOUT_S, LOOPBACK,
                                  HelicsBank, finish)

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--broker-address", default=None)
    p.add_argument("--interface", default=LOOPBACK)
    p.add_argument("--duration", type=float, default=5.0)
    p.add_argument("--macro-step", type=float, default=0.01)
    p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S,
                   help="wall-clock bound of every wait after the start, s")
    p.add_argument("--start-timeout", type=float, default=DEFAULT_START_TIMEOUT_S,
                   help="wall-clock bound of the wait for the other federates to join, s")
    p.add_argument("--fmu", default=None, help="FMU for the consistent start's probes")
    p.add_argument("--out", type=Path, default=None, help="CSV of the results")
    p.add_argument("--progress", action="store_true")
    args = p.parse_args(argv)
    bank = HelicsBank("grid", args.broker_address, args.interface, args.timeout,
                      args.start_timeout)
    c, hook, sample = coupling(bank, args.macro_step, args.fmu)
    try:
        # the bar on stdout: the federation runner keeps stderr for error messages
        table = c.run(args.duration, hook=hook, sample=sample,
                      progress=sys.stdout if args.progress else False)
    except Exception as exc:
        print(f"grid federate: {type(exc).__name__}: {exc}", file=sys.stderr)
        return finish(1)
    if args.out:
        table.to_csv(args.out, index=False, float_format="%.17g")
    n = len(table) - 1
    print(f"grid federate: {n} steps in {c.runtime_s:.2f} s "
          f"({c.runtime_s / n * 1e3:.2f} ms per step)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
