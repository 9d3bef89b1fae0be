"""hpfc_grid's GridCoupling sees every change a hook makes to the net between two macro
steps (issue 23): after each kind of change, the coupling's power flow is the one a fresh
`pandapower.runpp` of the same net (with the HPFC's injections of that step) gives, with
either power flow ("pandapower", which reuses Ybus while only PQ set-points change, and
"lightsim2grid", which solves without pandapower between two changes)."""

import copy

import numpy as np
import pandapower as pp
import pandapower.networks as pn
import pytest

from hpfc_grid.pandapower import GridCoupling

H = 0.01
CHANGE_AT = 0.02
DURATION = 0.03
LINE = 3  # case14 bus 2 -> bus 4 (0-based 1 -> 3)


def case():
    """case14 with a wind sgen at bus 8 and a closed line switch on line 10 (bus 8 - 9),
    so that every kind of element is there to change."""
    net = pn.case14()
    pp.create_sgen(net, 8, p_mw=10.0, q_mvar=0.0, name="wind")
    pp.create_switch(net, bus=8, element=10, et="l", closed=True, name="sw")
    return net


def _with(series, row, value):
    s = series.copy()
    s[row] = value(s[row]) if callable(value) else value
    return s


CHANGES = {
    "load out of service": lambda n: n.load.__setitem__("in_service", _with(n.load.in_service, 3, False)),
    "load set-point": lambda n: n.load.__setitem__("p_mw", _with(n.load.p_mw, 3, lambda v: v + 20)),
    "load scaling": lambda n: n.load.__setitem__("scaling", _with(n.load.scaling, 2, 0.5)),
    "new load": lambda n: pp.create_load(n, 12, p_mw=15.0, q_mvar=3.0),
    "sgen out of service": lambda n: n.sgen.__setitem__("in_service", _with(n.sgen.in_service, 0, False)),
    "sgen set-point": lambda n: n.sgen.__setitem__("p_mw", _with(n.sgen.p_mw, 0, 25.0)),
    "gen out of service": lambda n: n.gen.__setitem__("in_service", _with(n.gen.in_service, 1, False)),
    "gen p_mw": lambda n: n.gen.__setitem__("p_mw", _with(n.gen.p_mw, 0, lambda v: v + 15)),
    "gen vm_pu": lambda n: n.gen.__setitem__("vm_pu", _with(n.gen.vm_pu, 0, 1.03)),
    "ext_grid vm_pu": lambda n: n.ext_grid.__setitem__("vm_pu", _with(n.ext_grid.vm_pu, 0, 1.04)),
    "ext_grid va_degree": lambda n: n.ext_grid.__setitem__("va_degree", _with(n.ext_grid.va_degree, 0, 5.0)),
    "line x doubled": lambda n: n.line.__setitem__("x_ohm_per_km", _with(n.line.x_ohm_per_km, 6, lambda v: 2 * v)),
    "line length doubled": lambda n: n.line.__setitem__("length_km", _with(n.line.length_km, 6, lambda v: 2 * v)),
    "line out of service": lambda n: n.line.__setitem__("in_service", _with(n.line.in_service, 6, False)),
    "trafo vk doubled": lambda n: n.trafo.__setitem__("vk_percent", _with(n.trafo.vk_percent, 0, lambda v: 2 * v)),
    "trafo tap": lambda n: n.trafo.__setitem__("tap_pos", _with(n.trafo.tap_pos, 0, lambda v: (0 if np.isnan(v) else v) + 2)),
    "switch opened": lambda n: n.switch.__setitem__("closed", _with(n.switch.closed, 0, False)),
    "shunt q_mvar": lambda n: n.shunt.__setitem__("q_mvar", _with(n.shunt.q_mvar, 0, lambda v: 3 * v)),
    "shunt out of service": lambda n: n.shunt.__setitem__("in_service", _with(n.shunt.in_service, 0, False)),
}


def fresh(cp):
    """A fresh pandapower power flow of the coupling's net as it is now, with the HPFCs'
    injections of this step."""
    net = copy.deepcopy(cp.net)
    for h in cp.hpfcs.values():
        o = h.outputs
        net.load.loc[h.load, ["p_mw", "q_mvar"]] = (o["P_s"] * 100, o["Q_s"] * 100)
        net.sgen.loc[h.sgen, ["p_mw", "q_mvar"]] = (o["P_r"] * 100, o["Q_r"] * 100)
    pp.runpp(net, numba=False)
    return net


@pytest.mark.parametrize("power_flow", ["pandapower", "lightsim2grid"])
@pytest.mark.parametrize("kind", list(CHANGES))
def test_a_change_between_steps_is_seen(fmu_path, kind, power_flow):
    options = {} if power_flow == "pandapower" else dict(power_flow=power_flow)  # the default
    c = GridCoupling(case(), H, fmu_path=fmu_path, **options)
    c.add_hpfc(LINE, 0.5, 0.0, name="a")
    done = []
    devs = []

    def hook(cp, t):
        if t >= CHANGE_AT - 1e-12 and not done:
            CHANGES[kind](cp.net)
            done.append(t)

    before = []

    def sample(cp):
        if not done:
            before.append((cp.net.res_bus.vm_pu.to_numpy().copy(),
                           cp.net.res_bus.va_degree.to_numpy().copy()))
        if done:
            ref = fresh(cp)
            a, b = cp.net.res_bus, ref.res_bus
            ok = np.isfinite(b.vm_pu.to_numpy())
            devs.append((float(np.max(np.abs(a.vm_pu.to_numpy()[ok] - b.vm_pu.to_numpy()[ok]))),
                         float(np.max(np.abs(a.va_degree.to_numpy()[ok] - b.va_degree.to_numpy()[ok]))),
                         abs(cp.row()["slack_p"] * 100 - float(ref.res_ext_grid.p_mw.sum()))))
        return {}

    c.run(DURATION, hook=hook, sample=sample)
    assert done and len(devs) == round((DURATION - CHANGE_AT) / H) + 1
    dvm, dva, dp = (max(d[i] for d in devs) for i in range(3))
    assert dvm < 1e-6 and dva < 1e-5 and dp < 1e-4, (kind, dvm, dva, dp)
    # and the change did move the grid (else this test could not fail)
    vm0, va0 = before[-1]
    moved = max(float(np.nanmax(np.abs(c.net.res_bus.vm_pu.to_numpy() - vm0))),
                float(np.nanmax(np.abs(c.net.res_bus.va_degree.to_numpy() - va0))))
    assert moved > 1e-4, (kind, moved)
