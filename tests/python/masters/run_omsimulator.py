#!/usr/bin/env python3
"""Run one FMI 2.0 FMU with OpenModelica's OMSimulator (its C library) and record variables.

    python run_omsimulator.py FMU --step H --stop T --out OUT.csv [--mode cs|me]
        [--set NAME=VALUE ...] [--input-csv CSV] --record NAME [--record NAME ...]

The same arguments and output as run_libcosim.py and run_ecos.py (README.md in this
folder): start values by name, a piecewise-constant input table (the value at t = 0 is
also a start value; the value for t_n is set before the step t_n -> t_n+H), one CSV row
per communication point 0, H, ..., T, t = 0 being the state after initialisation.

With `--mode cs` (the default) the FMU goes into a weakly coupled system (OMSimulator's
fixed-step master "oms-ma") as its only component, through its Co-Simulation interface;
with `--mode me` into a strongly coupled system, through its Model Exchange interface,
integrated by OMSimulator's CVODE with the communication step as its largest step. The library is found as omsimulator.py says ($OMSIMULATOR_HOME, or the cache
of scripts/omsimulator-check).

Exit status 0 on success; otherwise 1 with a message on stderr.
"""

import argparse
import os
import sys
import tempfile

import omsimulator
from runner_common import (
    Failure, InputTable, comm_grid, parse_sets, read_model_variables, write_csv,
)
from runner_common import parse_args as common_parse_args

PROG = "run_omsimulator"
MODEL, SYSTEM, INSTANCE = "single", "root", "fmu"


def parse_args(argv):
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--mode", choices=["cs", "me"], default="cs")
    known, rest = pre.parse_known_args(argv)
    args = common_parse_args(rest, PROG, __doc__, ["0", "1", "2"], "0", "OMSimulator")
    args.mode = known.mode
    return args


def run(args):
    fmu_path = os.path.abspath(args.fmu)
    if not os.path.isfile(fmu_path):
        raise Failure(f"no such FMU: {args.fmu}")
    home = omsimulator.find_home()
    if home is None:
        raise Failure(f"no OMSimulator build: looked at {omsimulator.where_looked()}; "
                      "build it with scripts/omsimulator-check")
    md_vars = read_model_variables(fmu_path)
    n = comm_grid(args.step, args.stop)
    sets = parse_sets(args.set, md_vars)
    table = InputTable(args.input_csv, md_vars) if args.input_csv else None
    for name in args.record:
        if name not in md_vars:
            raise Failure(f"--record: no variable {name!r} in the FMU")
    h = args.step
    prefix = f"{MODEL}.{SYSTEM}.{INSTANCE}."
    with omsimulator.Oms(home) as oms, tempfile.TemporaryDirectory(prefix="oms-") as tmp:
        if args.log_level != "0":
            oms.option(f"--logLevel={args.log_level}")
        oms.temp_directory(tmp)
        oms.new_model(MODEL)
        # A weakly coupled system takes an FMU's Co-Simulation interface, a strongly
        # coupled one its Model Exchange interface (System::addSubModel); OMSimulator's
        # --mode flag only matters to its command line's own runs of a single .fmu.
        if args.mode == "cs":
            oms.add_system(f"{MODEL}.{SYSTEM}")
            oms.set_fixed_step_size(f"{MODEL}.{SYSTEM}", h)
        else:
            oms.add_system(f"{MODEL}.{SYSTEM}", omsimulator.SYSTEM_SC)
            # CVODE's largest step is the communication step, as the command line sets it.
            oms.set_variable_step_size(f"{MODEL}.{SYSTEM}", 1e-6, 1e-12, h)
        oms.add_sub_model(f"{MODEL}.{SYSTEM}.{INSTANCE}", fmu_path)
        oms.set_stop_time(MODEL, n * h)
        oms.no_result_file(MODEL)
        for name, kind, value in sets:
            oms.set_value(prefix + name, kind, value)

        def apply_inputs(t):
            if table is not None:
                for name, kind, value in zip(table.names, table.kinds, table.at(t)):
                    oms.set_value(prefix + name, kind, value)

        apply_inputs(0.0)  # start values, seen by the initialisation
        oms.instantiate(MODEL)
        apply_inputs(0.0)
        oms.initialize(MODEL)
        kinds = [md_vars[name]["type"] for name in args.record]

        def read():
            return [oms.get_value(prefix + name, kind) for name, kind in zip(args.record, kinds)]

        rows = [(0.0, read())]
        for k in range(n):
            apply_inputs(k * h)
            t = omsimulator.step_once(oms, MODEL, k * h, h, k)
            rows.append((t, read()))
        oms.terminate(MODEL)
        oms.delete(MODEL)
    write_csv(args.out, args.record, rows)


def main(argv=None):
    try:
        run(parse_args(sys.argv[1:] if argv is None else argv))
    except (Failure, omsimulator.OmsError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
