"""hpfc_grid's pandapower coupler on a net it was not written for (pandapower's case14):
the per-unit conversion, schedules held through a load step, several HPFCs, the HPFC's own
power balance, and the exceptions for bad input."""

import math

import numpy as np
import pandapower as pp
import pandapower.networks as pn
import pytest

from hpfc_grid import (FmuError, HpfcFmu, ParameterRangeError, PowerFlowError,
                       UnknownLineError)
from hpfc_grid.pandapower import GridCoupling

H = 0.01
LINE_A = 3  # case14 bus 2 -> bus 4 (0-based 1 -> 3), 135 kV, a PV bus to a PQ bus
LINE_B = 6  # bus 4 -> bus 5 (3 -> 4), between two PQ buses; its flow runs 5 -> 4
STEP_LOAD_BUS, STEP_MW, STEP_AT = 4, 30.0, 0.1


def plain_flows():
    net = pn.case14()
    pp.runpp(net, numba=False)
    return net


def nominal_plant(fmu_path):
    """Start values that make the FMU's plant converters equal to its nominal model (no
    +10 % mismatch): FT-C then tracks without a steady-state offset."""
    names = ("R_sh1", "X_sh1", "R_sh2", "X_sh2", "X_dc", "C_series")
    with HpfcFmu(fmu_path) as fmu:
        return {f"plant.{n}": fmu.get(f"nominal.{n}") for n in names}


def load_step(coupling, t):
    if t >= STEP_AT - 1e-12 and not getattr(coupling, "_stepped", False):
        pp.create_load(coupling.net, STEP_LOAD_BUS, p_mw=STEP_MW, name="step")
        coupling._stepped = True


@pytest.fixture(scope="module")
def two_hpfcs(fmu_path):
    plain = plain_flows()
    res = plain.res_line
    sched = {
        "a": (-res.p_to_mw[LINE_A] / 100, -res.q_to_mvar[LINE_A] / 100),
        # reversed: bus 5 is bus s, so the schedule is the flow into bus 4 (from-end, -p_from)
        "b": (-res.p_from_mw[LINE_B] / 100, -res.q_from_mvar[LINE_B] / 100),
    }
    c = GridCoupling(pn.case14(), H, fmu_path=fmu_path)
    start = nominal_plant(fmu_path)
    c.add_hpfc(LINE_A, *sched["a"], name="a", start_values=start)
    c.add_hpfc(LINE_B, *sched["b"], name="b", reverse=True, start_values=start)
    with HpfcFmu(fmu_path) as fmu:
        R_sh = (fmu.get("nominal.R_sh1"), fmu.get("nominal.R_sh2"))
    table = c.run(0.3, hook=load_step)
    return dict(c=c, table=table, sched=sched, plain=plain, R_sh=R_sh)


def test_line_replaced_and_impedance_in_fmu_per_unit(two_hpfcs):
    c, plain = two_hpfcs["c"], two_hpfcs["plain"]
    a = c.hpfcs["a"]
    assert not c.net.line.in_service[LINE_A] and not c.net.line.in_service[LINE_B]
    assert (a.bus_s, a.bus_r) == (1, 3) and (c.hpfcs["b"].bus_s, c.hpfcs["b"].bus_r) == (4, 3)
    row = plain.line.loc[LINE_A]
    z_base = 135.0 ** 2 / 100.0
    assert a.start_values["plant.R_line"] == pytest.approx(
        1.5 * row.r_ohm_per_km * row.length_km / z_base, rel=1e-12)
    assert a.start_values["nominal.X_line"] == pytest.approx(
        1.5 * row.x_ohm_per_km * row.length_km / z_base, rel=1e-12)
    # With the factor 1.5 the FMU's line dissipates what pandapower's line does at the
    # same flow (the rest: pandapower's charging current); without it, 2/3 of that.
    last = two_hpfcs["table"].iloc[0]
    line_loss = 1.5 * a.start_values["plant.R_line"] * (last["a.i_d"] ** 2 + last["a.i_q"] ** 2)
    plain_loss = plain.res_line.pl_mw[LINE_A] / 100
    assert line_loss == pytest.approx(plain_loss, rel=0.03), (line_loss, plain_loss)


def test_start_reproduces_the_plain_power_flow(two_hpfcs):
    """References = the lines' own flows: at t = 0 every bus voltage is the plain power
    flow's (the converter losses go to the slack and move angles a little)."""
    c, plain, t = two_hpfcs["c"], two_hpfcs["plain"], two_hpfcs["table"]
    first = t.iloc[0]
    for name in ("a", "b"):
        P, Q = two_hpfcs["sched"][name]
        assert first[f"{name}.P_r"] == pytest.approx(P, abs=1e-9)
        assert first[f"{name}.Q_r"] == pytest.approx(Q, abs=1e-9)
        h = c.hpfcs[name]
        assert first[f"{name}.Vr_mag"] == pytest.approx(plain.res_bus.vm_pu[h.bus_r], abs=1e-4)
        ang = math.radians(plain.res_bus.va_degree[h.bus_r] - plain.res_bus.va_degree[h.bus_s])
        assert first[f"{name}.Vr_angle"] == pytest.approx(ang, abs=math.radians(0.1))  # measured 0.005, 0.063 deg
    # consistent start: before the load step nothing moves
    before = t[t.time < STEP_AT - 1e-9]
    for col in ("a.P_r", "a.Q_r", "b.P_r", "b.Q_r", "a.Vr_angle", "b.Vr_angle"):
        assert np.ptp(before[col]) < 1e-4, (col, np.ptp(before[col]))


def test_schedules_held_through_a_load_step(two_hpfcs):
    t, sched = two_hpfcs["table"], two_hpfcs["sched"]
    # the step does move the grid: the HPFCs' bus angles change, and in the plain grid the
    # same step changes both lines' flows by well over 1 MW
    assert abs(t["a.Vr_angle"].iloc[-1] - t["a.Vr_angle"].iloc[0]) > math.radians(0.3)
    net = plain_flows()
    pp.create_load(net, STEP_LOAD_BUS, p_mw=STEP_MW)
    pp.runpp(net, numba=False)
    for line in (LINE_A, LINE_B):
        assert abs(net.res_line.p_to_mw[line] - two_hpfcs["plain"].res_line.p_to_mw[line]) > 1.0
    after = t[t.time >= STEP_AT + 0.05]
    for name in ("a", "b"):
        P, Q = sched[name]
        # plant = nominal: FT-C has no steady-state offset (measured 6e-8)
        assert np.max(np.abs(after[f"{name}.P_r"] - P)) < 1e-5
        assert np.max(np.abs(after[f"{name}.Q_r"] - Q)) < 1e-5
    assert len(t) == 31 and t.time.iloc[-1] == pytest.approx(0.3)


def test_each_hpfc_draws_its_delivery_plus_copper_losses(two_hpfcs):
    t, c = two_hpfcs["table"], two_hpfcs["c"]
    R_sh1, R_sh2 = two_hpfcs["R_sh"]
    for name in ("a", "b"):
        R = c.hpfcs[name].start_values["plant.R_line"]
        x = t.iloc[-1]
        g = lambda k: x[f"{name}.{k}"]  # noqa: E731
        copper = 1.5 * (R * (g("i_d") ** 2 + g("i_q") ** 2)
                        + R_sh1 * (g("i_sh1d") ** 2 + g("i_sh1q") ** 2)
                        + R_sh2 * (g("i_sh2d") ** 2 + g("i_sh2q") ** 2))
        assert g("P_s") - g("P_r") == pytest.approx(copper, abs=1e-4)
        assert g("P_s") - g("P_r") > 0
        # and the grid got exactly those injections
        load = c.net.res_load.p_mw[c.hpfcs[name].load] / 100
        assert load == pytest.approx(g("P_s"), abs=1e-12)


def test_set_reference_from_the_hook(fmu_path):
    c = GridCoupling(pn.case14(), H, fmu_path=fmu_path)
    c.add_hpfc(LINE_A, 0.5, 0.0, name="a")

    def hook(cp, t):
        if t >= 0.05 - 1e-12:
            cp.set_reference("a", P_ref=0.6)

    t = c.run(0.2, hook=hook)
    assert t["a.P_ref"].iloc[-1] == 0.6
    assert t["a.P_r"].iloc[-1] == pytest.approx(0.6, abs=2e-3)
    assert t["a.P_r"].iloc[3] == pytest.approx(0.5, abs=2e-3)


def test_unknown_or_unusable_lines(fmu_path):
    c = GridCoupling(pn.case14(), H, fmu_path=fmu_path)
    with pytest.raises(UnknownLineError, match="no line 99"):
        c.add_hpfc(99, 0.5, 0.0)
    c.add_hpfc(LINE_A, 0.5, 0.0)
    with pytest.raises(ValueError, match="already carries an HPFC"):
        c.add_hpfc(LINE_A, 0.5, 0.0)
    net = pn.case_ieee30()
    # line 27 (buses 25-26 in 1-based numbering) is bus 26's only connection
    c = GridCoupling(net, H, fmu_path=fmu_path)
    c.add_hpfc(27, 0.03, 0.0)
    with pytest.raises(PowerFlowError, match="cut off from every slack"):
        c.run(0.02)


def test_data_outside_the_fmu_ranges(fmu_path):
    c = GridCoupling(pn.case14(), H, fmu_path=fmu_path)
    # P_ref: the range modelDescription.xml declares
    with pytest.raises(ParameterRangeError, match=r"P_ref.*\[-100(\.0)?, 100(\.0)?\]"):
        c.add_hpfc(LINE_A, 500.0, 0.0)
    # controller: the range modelDescription.xml declares
    with pytest.raises(ParameterRangeError, match=r"controller = 7 is outside the range \[1, 4\]"):
        c.add_hpfc(LINE_A, 0.5, 0.0, controller=7)
    with pytest.raises(ParameterRangeError, match="no variable 'nonsense'"):
        c.add_hpfc(LINE_A, 0.5, 0.0, start_values={"nonsense": 1.0})
    net = pn.case14()
    net.line.loc[LINE_A, "r_ohm_per_km"] = -1.0
    with pytest.raises(ParameterRangeError, match=r"plant.R_line.*outside the range \[0(\.0)?, 2(\.0)?\]"):
        GridCoupling(net, H, fmu_path=fmu_path).add_hpfc(LINE_A, 0.5, 0.0)
    assert net.line.in_service[LINE_A], "a refused HPFC must leave the net as it was"


def test_failed_power_flow_names_the_time(fmu_path):
    c = GridCoupling(pn.case14(), H, fmu_path=fmu_path)
    c.add_hpfc(LINE_A, 0.5, 0.0)

    def hook(cp, t):
        if t >= 0.03 - 1e-12:
            cp.net.load.loc[0, "p_mw"] = 1e5

    with pytest.raises(PowerFlowError, match=r"t = 0.03 s"):
        c.run(0.1, hook=hook)


def test_fmu_error_carries_the_fmu_log(fmu_path):
    c = GridCoupling(pn.case14(), H, fmu_path=fmu_path)
    # the smallest DC link the FMU admits (1/(w C_dc) = 100): its solver gives up
    c.add_hpfc(LINE_A, 0.5, 0.0, start_values={"plant.X_dc": 100.0, "nominal.X_dc": 100.0})
    with pytest.raises(FmuError, match=r"fmi2DoStep.*failed(.|\n)*FMU log:(.|\n)*solver"):
        c.run(0.05)
    with pytest.raises(FmuError, match="no steady operating point"):
        c2 = GridCoupling(pn.case14(), H, fmu_path=fmu_path)
        c2.add_hpfc(LINE_A, 0.5, 0.0, start_values={"plant.R_sh1": 1.0})
        c2.run(0.02)


def test_power_flow_recycling_sees_what_a_hook_changes(fmu_path):
    """Only PQ changes are recycled; a generator set-point or a switched line gets a full
    power flow (pandapower's recycle would ignore both)."""
    from hpfc_grid._tables import Fingerprint
    from hpfc_grid.pandapower import _IGNORED, _SKIP

    net = pn.case14()
    pp.runpp(net, numba=False)
    fp = Fingerprint(_SKIP, _IGNORED)
    fp.take(net)
    assert fp.changed(net) is None  # stable while nothing changes: recycled
    net.load.loc[0, "p_mw"] += 1.0
    assert fp.changed(net) is None  # a PQ value: recycle handles it
    net.gen.loc[0, "vm_pu"] += 0.01
    assert fp.changed(net) == "gen"
    c = GridCoupling(pn.case14(), H, fmu_path=fmu_path)
    c.add_hpfc(LINE_A, 0.5, 0.0, name="a")
    gen_bus = int(c.net.gen.bus[0])

    def hook(cp, t):
        if t >= 0.05 - 1e-12:
            cp.net.gen.loc[0, "vm_pu"] = 1.03
        if t >= 0.1 - 1e-12:
            cp.net.line.loc[LINE_B, "in_service"] = False

    t = c.run(0.15, hook=hook, sample=lambda cp: {"vm_gen": cp.net.res_bus.vm_pu[gen_bus],
                                                   "p_b": cp.net.res_line.p_from_mw[LINE_B]})
    assert t.vm_gen.iloc[3] == pytest.approx(pn.case14().gen.vm_pu[0], abs=1e-9)
    assert t.vm_gen.iloc[-1] == pytest.approx(1.03, abs=1e-9)
    assert abs(t.p_b.iloc[8]) > 1 and t.p_b.iloc[-1] == 0
