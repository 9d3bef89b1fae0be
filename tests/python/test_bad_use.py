"""Misuse of the FMU through fmpy: NaN inputs, out-of-range parameters, a wrong GUID and an
illegal call sequence. Each case runs in its own subprocess (bad_use_driver.py), so a
crash of the FMU fails the test instead of the test session.

fmpy reports every status above fmi2Warning by raising fmpy.fmi1.FMICallException with
`.status` (2 = fmi2Discard, 3 = fmi2Error); a NULL from fmi2Instantiate raises a plain
Exception("Failed to instantiate model").
"""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

DRIVER = Path(__file__).resolve().parent / "bad_use_driver.py"
FMI2_DISCARD = 2
FMI2_ERROR = 3


@pytest.fixture(scope="module")
def run_case(fmu_path):
    cache = {}

    def run(case):
        if case not in cache:
            proc = subprocess.run([sys.executable, str(DRIVER), str(fmu_path), case],
                                  capture_output=True, text=True, timeout=120)
            assert proc.returncode == 0, (
                f"case {case}: driver exited with status {proc.returncode} "
                f"(negative = killed by signal)\n--- stderr ---\n{proc.stderr[-4000:]}"
                f"\n--- stdout ---\n{proc.stdout[-2000:]}")
            cache[case] = json.loads(proc.stdout.strip().splitlines()[-1])
        return cache[case]

    return run


def messages_with(report, status):
    return [m for s, _, m in report["messages"] if s == status]


def test_nan_input_is_discarded_and_simulation_continues(run_case):
    r = run_case("nan_input")
    assert r["status"] == FMI2_DISCARD, f"fmi2SetReal(P_ref = NaN) returned {r['status']}"
    discards = messages_with(r, FMI2_DISCARD)
    assert any(re.search(r"\bP_ref\b", m) for m in discards), r["messages"]
    # value kept, and the FMU keeps stepping (the driver steps 190 more times)
    assert r["P_ref_after"] == pytest.approx(0.8, abs=0)
    assert r["stepped_to"] == pytest.approx(0.02)
    assert math.isfinite(r["P_r_after"]) and abs(r["P_r_after"] - 0.8) < 0.05, r["P_r_after"]
    assert not messages_with(r, FMI2_ERROR), r["messages"]


@pytest.mark.parametrize("case, name", [
    ("param:alpha=1.5", "alpha"),
    ("param:plant.R_line=-1", "plant.R_line"),
    ("int:controller=7", "controller"),
])
def test_out_of_range_parameter_is_discarded(run_case, case, name):
    r = run_case(case)
    assert r["status"] == FMI2_DISCARD, f"{case}: setter returned {r['status']}"
    discards = messages_with(r, FMI2_DISCARD)
    assert any(re.search(r"(?<![\w.])" + re.escape(name) + r"(?![\w.])", m)
               for m in discards), r["messages"]
    # the previous (start) value is kept and the FMU still initialises and steps
    assert r["value_after"] == r["start"], (r["value_after"], r["start"])
    assert math.isfinite(r["P_r_after"])
    assert not messages_with(r, FMI2_ERROR), r["messages"]


def test_wrong_guid_fails_instantiation(run_case):
    r = run_case("guid")
    assert r["instantiated"] is False, "fmi2Instantiate accepted a wrong GUID"
    errors = messages_with(r, FMI2_ERROR)
    assert any("GUID" in m for m in errors), r["messages"]
    assert any(r["wrong_guid"] in m for m in errors), r["messages"]


def test_wrong_guid_message_is_plain_text(run_case):
    """The message is read by users: no Rust Debug formatting such as Some("...")."""
    r = run_case("guid")
    for m in messages_with(r, FMI2_ERROR):
        if "GUID" in m:
            assert not re.search(r"\b(Some|None|Ok|Err)\(", m), m


def test_illegal_call_sequence_is_an_error(run_case):
    r = run_case("illegal_dostep")
    assert r["status"] == FMI2_ERROR, f"fmi2DoStep before initialisation returned {r['status']}"
    errors = messages_with(r, FMI2_ERROR)
    assert any(re.search(r"illegal call sequence: fmi2DoStep in state \w+", m)
               for m in errors), r["messages"]
