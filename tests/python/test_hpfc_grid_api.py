"""hpfc_grid as a grid engineer uses it (issue 23): errors that name their cause, the plant
as an explicit choice, res_hpfc in MW and Mvar, lines by name, the fast power flow against
pandapower's, a quiet progress off a terminal, the plot helper, the type check and the
package README's example."""

import inspect
import io
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandapower as pp
import pandapower.networks as pn
import pytest

from hpfc_grid import (FmuFileError, HpfcFmu, ParameterRangeError, UnknownHpfcError,
                       UnknownLineError)
from hpfc_grid.pandapower import GridCoupling

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "python" / "hpfc_grid"
H = 0.01
LINE = 3


def plain_flow(line=LINE):
    net = pn.case14()
    pp.runpp(net, numba=False)
    return -net.res_line.p_to_mw[line] / 100, -net.res_line.q_to_mvar[line] / 100


# -- errors ---------------------------------------------------------------------------------
def test_a_missing_fmu_path_is_an_fmu_file_error(tmp_path):
    missing = tmp_path / "nowhere.fmu"
    with pytest.raises(FmuFileError, match=r"no FMU at .*nowhere\.fmu: the file does not exist"):
        HpfcFmu(missing)
    with pytest.raises(FmuFileError, match="does not exist"):
        GridCoupling(pn.case14(), H, fmu_path=missing)


def test_a_file_that_is_not_an_fmu_is_an_fmu_file_error(tmp_path):
    bogus = tmp_path / "bogus.fmu"
    bogus.write_text("not a zip archive")
    with pytest.raises(FmuFileError, match=r"bogus\.fmu is not an FMU: an FMU is a zip archive"):
        HpfcFmu(bogus)
    with pytest.raises(FmuFileError, match="is not an FMU: it is a directory"):
        HpfcFmu(tmp_path)


def test_set_reference_names_the_unknown_hpfc_and_the_bad_value(fmu_path):
    c = GridCoupling(pn.case14(), H, fmu_path=fmu_path)
    c.add_hpfc(LINE, 0.5, 0.0, name="a")
    with pytest.raises(UnknownHpfcError, match=r"no HPFC named 'Z' \(HPFCs: \['a'\]\)"):
        c.set_reference("Z", P_ref=0.1)
    with pytest.raises(ParameterRangeError, match=r"P_ref = 500.0 is outside the range"):
        c.set_reference("a", P_ref=500.0)
    with pytest.raises(ParameterRangeError, match="Q_ref = 'x' is not a number"):
        c.set_reference("a", Q_ref="x")
    assert c.hpfcs["a"].P_ref == 0.5  # a refused change leaves the schedule as it was


def test_lines_by_index_or_name(fmu_path):
    net = pn.case14()
    net.line["name"] = None
    net.line.loc[LINE, "name"] = "2-4"
    net.line.loc[[5, 7], "name"] = "twin"
    c = GridCoupling(net, H, fmu_path=fmu_path)
    assert c.add_hpfc("2-4", 0.5, 0.0, name="a").line == LINE
    with pytest.raises(UnknownLineError, match=r"2 lines are named 'twin' \(indices \[5, 7\]\)"):
        c.add_hpfc("twin", 0.5, 0.0)
    with pytest.raises(UnknownLineError, match=r"no line 'nope'.*names: \['2-4', 'twin', 'twin'\]"):
        c.add_hpfc("nope", 0.5, 0.0)


# -- the plant --------------------------------------------------------------------------------
def offset(fmu_path, plant, duration=1.0):
    P, Q = plain_flow()
    c = GridCoupling(pn.case14(), H, fmu_path=fmu_path, plant=plant)
    h = c.add_hpfc(LINE, P, Q, name="a")
    t = c.run(duration)
    return abs(t["a.P_r"].iloc[-1] - P), abs(t["a.Q_r"].iloc[-1] - Q), h


def test_the_plant_is_an_explicit_choice(fmu_path):
    dp_n, dq_n, h_n = offset(fmu_path, "nominal")
    dp_p, dq_p, h_p = offset(fmu_path, "paper")
    with HpfcFmu(fmu_path) as fmu:
        for name in ("R_sh1", "X_sh1", "R_sh2", "X_sh2", "X_dc", "C_series"):
            assert h_n.start_values[f"plant.{name}"] == fmu.get(f"nominal.{name}")
            assert f"plant.{name}" not in h_p.start_values  # the FMU's own, 10 % off
            assert fmu.get(f"plant.{name}") == pytest.approx(1.1 * fmu.get(f"nominal.{name}"),
                                                             rel=1e-9) or \
                fmu.get(f"plant.{name}") == pytest.approx(0.9 * fmu.get(f"nominal.{name}"),
                                                          rel=1e-9)
    # nominal: no steady offset; paper: the robustness test's offset of some 1e-3 pu
    assert max(dp_n, dq_n) < 1e-5, (dp_n, dq_n)
    assert 5e-4 < max(dp_p, dq_p) < 1e-2, (dp_p, dq_p)
    assert GridCoupling.__init__.__defaults__ is not None
    assert inspect.signature(GridCoupling).parameters["plant"].default == "nominal"
    with pytest.raises(ParameterRangeError, match="plant must be one of"):
        GridCoupling(pn.case14(), H, fmu_path=fmu_path, plant="robust")


def test_andes_refresh_default_is_the_documented_tds():
    import hpfc_grid.andes as ha

    assert inspect.signature(ha.AndesCoupling).parameters["refresh"].default == "tds"
    assert '`refresh="tds"` (the default' in ha.__doc__


# -- res_hpfc and the two power flows -------------------------------------------------------
@pytest.fixture(scope="module")
def two_runs(fmu_path):
    runs = {}
    for pf in ("pandapower", "lightsim2grid"):
        net = pn.case14()
        c = GridCoupling(net, H, fmu_path=fmu_path, power_flow=pf)
        c.add_hpfc(LINE, 0.5, 0.0, name="a")
        c.add_hpfc(6, 0.6, -0.1, name="b", reverse=True)

        def hook(cp, t):
            cp.net.load.loc[2, "p_mw"] = 94.2 + 20 * (t >= 0.05)

        runs[pf] = (c, c.run(0.15, hook=hook))
    return runs


def test_res_hpfc_in_mw_and_mvar_beside_res_line(two_runs):
    c, t = two_runs["pandapower"]
    res = c.net.res_hpfc
    assert list(res.index) == [LINE, 6] and list(res.name) == ["a", "b"]
    last = t.iloc[-1]
    a, b = res.loc[LINE], res.loc[6]
    # a: bus s is the from-end; b is reversed, so its from-end is bus r
    assert a.p_from_mw == pytest.approx(last["a.P_s"] * 100, abs=1e-9)
    assert a.p_to_mw == pytest.approx(-last["a.P_r"] * 100, abs=1e-9)
    assert b.p_from_mw == pytest.approx(-last["b.P_r"] * 100, abs=1e-9)
    assert b.q_to_mvar == pytest.approx(last["b.Q_s"] * 100, abs=1e-9)
    for r, n in ((a, "a"), (b, "b")):
        assert r.pl_mw == pytest.approx((last[f"{n}.P_s"] - last[f"{n}.P_r"]) * 100, abs=1e-9)
        assert r.pl_mw > 0 and r.v_dc_pu == pytest.approx(last[f"{n}.v_dc"], abs=1e-12)
        assert r.status == "on schedule"
    assert res.p_ref_mw.tolist() == pytest.approx([50.0, 60.0])
    # the replaced lines are out of service in res_line (their flow is in res_hpfc)
    assert c.net.res_line.p_from_mw[[LINE, 6]].abs().max() == 0


def test_lightsim2grid_power_flow_agrees_with_pandapowers(two_runs):
    (cp, tp), (cl, tl) = two_runs["pandapower"], two_runs["lightsim2grid"]
    assert list(tp.columns) == list(tl.columns) and len(tp) == len(tl) == 16
    dev = max(float(np.max(np.abs(tp[k] - tl[k]))) for k in tp.columns)
    # both Newtons stop at 1e-8 MVA of mismatch; through the FMU's feedback the runs then
    # differ by 7.5e-7 at most (measured, all columns: pu, rad, Mvar/100)
    assert dev < 1e-5, dev
    # lightsim2grid: pandapower ran only at the start, at the load step and at the end
    assert cl.full_power_flows <= 4 < cp.full_power_flows + 4
    assert set(cl.timing) >= {"fmu", "power_flow", "user", "glue"}


# -- progress, plot, types, README ------------------------------------------------------------
def test_progress_off_a_terminal_is_a_few_plain_lines(fmu_path):
    c = GridCoupling(pn.case14(), H, fmu_path=fmu_path)
    c.add_hpfc(LINE, 0.5, 0.0)
    out = io.StringIO()
    c.run(0.2, progress=out)
    text = out.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert 2 <= len(lines) <= 12 and lines[-1].startswith("HPFC x1 + pandapower: 20/20 steps")


def test_plot_schedules_draws_schedule_delivery_and_v_dc(two_runs):
    import matplotlib

    matplotlib.use("Agg")
    from hpfc_grid.plot import plot_schedules

    _, t = two_runs["pandapower"]
    fig = plot_schedules(t, ["a"])
    p, q, v = fig.axes
    drawn = {line.get_label(): line.get_ydata() for ax in fig.axes for line in ax.lines}
    assert np.allclose(drawn["a P_r"], t["a.P_r"] * 100)
    assert np.allclose(drawn["a Q_ref"], t["a.Q_ref"] * 100)
    assert np.allclose(drawn["a v_dc"], t["a.v_dc"])
    with pytest.raises(UnknownHpfcError, match="no HPFC"):
        plot_schedules(t, ["zz"])


def test_mypy_checks_the_public_api():
    p = subprocess.run([sys.executable, "-m", "mypy", "--no-incremental",
                        "--config-file", str(PACKAGE / "pyproject.toml")],
                       capture_output=True, text=True, timeout=600, cwd=PACKAGE)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "Success" in p.stdout


def test_the_readme_example_runs(fmu_path, tmp_path):
    text = (PACKAGE / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the package README has no python example"
    r = subprocess.run([sys.executable, "-c", "import matplotlib; matplotlib.use('Agg')\n"
                        + blocks[0]], capture_output=True, text=True, timeout=300,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "on schedule" in r.stdout and (tmp_path / "hpfcs.png").stat().st_size > 10_000
