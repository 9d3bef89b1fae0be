"""What run_libcosim.py and run_ecos.py share: reading the FMU's variables, start values,
the piecewise-constant input table, the communication grid, CSV output and the command
line (see README.md in this folder)."""

import argparse
import csv
import math
import os
import xml.etree.ElementTree as ET
import zipfile

class Failure(Exception):
    pass



def read_model_variables(fmu_path):
    """name -> dict(vr, type, causality, variability) from modelDescription.xml."""
    try:
        with zipfile.ZipFile(fmu_path) as z:
            xml = z.read("modelDescription.xml")
    except (OSError, KeyError, zipfile.BadZipFile) as e:
        raise Failure(f"cannot read modelDescription.xml from {fmu_path}: {e}")
    root = ET.fromstring(xml)
    if root.get("fmiVersion") != "2.0":
        raise Failure(f"{fmu_path}: fmiVersion is {root.get('fmiVersion')!r}, expected '2.0'")
    if root.find("CoSimulation") is None:
        raise Failure(f"{fmu_path}: no <CoSimulation> element")
    variables = {}
    mv = root.find("ModelVariables")
    for sv in (mv if mv is not None else []):
        kind = next((c.tag for c in sv if c.tag in
                     ("Real", "Integer", "Boolean", "String", "Enumeration")), None)
        variables[sv.get("name")] = dict(
            vr=int(sv.get("valueReference")), type=kind,
            causality=sv.get("causality", "local"),
            variability=sv.get("variability", "continuous"))
    return variables


def convert(value, kind, name):
    try:
        if kind == "Real":
            return float(value)
        if kind in ("Integer", "Enumeration"):
            f = float(value)
            if f != int(f):
                raise ValueError
            return int(f)
        if kind == "Boolean":
            v = str(value).strip().lower()
            if v in ("1", "true", "1.0"):
                return True
            if v in ("0", "false", "0.0"):
                return False
            raise ValueError
        if kind == "String":
            return str(value)
    except ValueError:
        pass
    raise Failure(f"invalid {kind} value {value!r} for {name}")


def parse_sets(items, variables):
    out = []
    for item in items or []:
        if "=" not in item:
            raise Failure(f"--set expects NAME=VALUE, got {item!r}")
        name, value = item.split("=", 1)
        name = name.strip()
        if name not in variables:
            raise Failure(f"--set: no variable {name!r} in the FMU")
        kind = variables[name]["type"]
        out.append((name, kind, convert(value.strip(), kind, name)))
    return out


class InputTable:
    """Piecewise-constant input signals from an fmpy-style CSV."""

    def __init__(self, path, variables):
        with open(path, newline="") as f:
            rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
        if not rows:
            raise Failure(f"{path}: empty input CSV")
        header = [h.strip() for h in rows[0]]
        if not header or header[0] != "time":
            raise Failure(f"{path}: first column must be 'time'")
        self.names = header[1:]
        self.kinds = []
        for n in self.names:
            if n not in variables:
                raise Failure(f"{path}: column {n!r} is not a variable of the FMU")
            v = variables[n]
            if v["causality"] != "input" and v["variability"] != "tunable":
                raise Failure(f"{path}: column {n!r} is neither an input nor a tunable parameter")
            if v["type"] not in ("Real", "Integer", "Boolean"):
                raise Failure(f"{path}: column {n!r} has unsupported type {v['type']}")
            self.kinds.append(v["type"])
        self.times, self.values = [], []
        for lineno, r in enumerate(rows[1:], start=2):
            if len(r) != len(header):
                raise Failure(f"{path}:{lineno}: expected {len(header)} columns, got {len(r)}")
            try:
                t = float(r[0])
            except ValueError:
                raise Failure(f"{path}:{lineno}: bad time {r[0]!r}")
            if self.times and t < self.times[-1]:
                raise Failure(f"{path}:{lineno}: time goes backwards")
            self.times.append(t)
            self.values.append([convert(c.strip(), k, n)
                                for c, k, n in zip(r[1:], self.kinds, self.names)])
        if not self.times:
            raise Failure(f"{path}: no data rows")

    def at(self, t):
        """Values at time t: last row with time <= t (first row before the table starts)."""
        eps = 1e-12 + 1e-9 * abs(t)
        # linear scan from a cached position (communication points are increasing)
        j = getattr(self, "_pos", 0)
        if j >= len(self.times) or self.times[j] > t + eps:
            j = 0
        while j + 1 < len(self.times) and self.times[j + 1] <= t + eps:
            j += 1
        self._pos = j
        return self.values[j]


def comm_grid(step, stop):
    if not (step > 0 and math.isfinite(step)):
        raise Failure("--step must be > 0")
    if not (stop >= 0 and math.isfinite(stop)):
        raise Failure("--stop must be >= 0")
    n = int(round(stop / step))
    if abs(n * step - stop) > 1e-9 * max(step, stop):
        raise Failure(f"--stop {stop} is not a multiple of --step {step}")
    return n


def fmt_time(t):
    return repr(float(f"{t:.12g}"))


def fmt_value(v):
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_csv(path, names, rows):
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    with open(path, "w", newline="") as f:
        f.write("time," + ",".join(names) + "\n")
        for t, vals in rows:
            f.write(fmt_time(t) + "," + ",".join(fmt_value(v) for v in vals) + "\n")


def parse_args(argv, prog, doc, log_levels, default_level, master):
    p = argparse.ArgumentParser(prog=prog, description=doc.split("\n")[0])
    p.add_argument("fmu")
    p.add_argument("--step", type=float, required=True, help="communication step size H [s]")
    p.add_argument("--stop", type=float, required=True, help="stop time T [s] (start is 0)")
    p.add_argument("--out", required=True, help="output CSV")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--input-csv")
    p.add_argument("--record", action="append", required=True, metavar="NAME")
    p.add_argument("--log-level", default=default_level, choices=log_levels,
                   help=f"{master} console log level (default: {default_level})")
    return p.parse_args(argv)
