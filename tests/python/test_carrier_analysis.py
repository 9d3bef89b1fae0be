"""The sampled-loop analysis of report_tool/carrier.py (docs/model.md section 2.2, "The
carrier limit"): its circuit, its describing functions and the directions its boundary
must move in. No FMU needed; a few seconds.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from report_tool import carrier as c  # noqa: E402


def test_the_circuits_resonance_is_vsc2s_series_path():
    """With both converters as fixed voltage sources, the average circuit's lightly damped
    modes lie at the closed-form resonances, shifted by the dq frame's 50 Hz."""
    law = c.Law("K")
    x0, xi0 = c.operating_point(law)
    vs, vr = c._inputs(c.OPERATING)
    u0, _ = law.control(x0, xi0, vs, vr, c.OPERATING, c.elements(c.NOMINAL))
    A = c._jacobian(lambda x: c.plant_rate(x, u0, vs, vr, c.elements(c.PLANT)), x0)
    freqs = sorted({round(abs(z.imag) / (2 * math.pi)) for z in np.linalg.eigvals(A)})
    res = c.resonances()
    e = c.elements(c.PLANT)
    l_par = e["l_sh2"] * e["l_line"] / (e["l_sh2"] + e["l_line"])
    assert res["L_sh2_C_line"] == pytest.approx(1 / (2 * math.pi * math.sqrt(l_par * e["c"])))
    assert 4.8e3 < res["L_sh2_C_line"] < 4.9e3
    for f in (res["L_sh2_C_line"] - c.F0, res["L_sh2_C_line"] + c.F0):
        assert min(abs(f - g) for g in freqs) < 5, (f, freqs)


def test_describing_functions_have_their_known_limits():
    g = c.GAINS
    # ECN-C: mu + rho g_m eps for small errors, towards mu for large ones
    assert c.describing_gain("ECN-C", 1e-7) == pytest.approx(g["mu"] + g["rho"] * g["g_m"] * g["eps"], rel=1e-6)
    assert c.describing_gain("ECN-C", 100.0) == pytest.approx(g["mu"] + 4 * g["rho"] * g["g_m"] / (math.pi * 100), rel=1e-3)
    # sig^alpha alone: N(A) = A^(alpha-1) 2 Gamma((alpha+2)/2) / (sqrt(pi) Gamma((alpha+3)/2))
    a, A = g["alpha"], 0.3
    exact = A ** (a - 1) * 2 * math.gamma((a + 2) / 2) / (math.sqrt(math.pi) * math.gamma((a + 3) / 2))
    ft = c.describing_gain("FT-C", A) - c.describing_gain("ECN-C", A)
    assert ft == pytest.approx(g["beta"] * exact, rel=1e-3)


def test_at_2_khz_the_limit_is_the_single_channels():
    """Where the resonance folds near 0 Hz the inductor's own limit K T_s / L = 2 holds."""
    k = c.largest_stable_gain(2000.0)
    assert k * 250e-6 / c.elements(c.PLANT)["l_sh2"] == pytest.approx(c.single_channel_limit(False), rel=0.05)
    # and FT-C's describing gain meets it at a bounded error: a limit cycle, not divergence
    assert 0.01 < c.limit_cycle_amplitude("FT-C", k) < 0.2


def test_the_resonance_at_the_nyquist_frequency_is_unstable_for_every_gain():
    """5 kHz: f_2 = 4.84 kHz next to the Nyquist frequency; ten times the series C moves it away."""
    assert c.largest_stable_gain(5000.0) == 0.0
    assert c.spectral_radius(5000.0, c.Law("PI")) > 1.1
    assert c.spectral_radius(5000.0, c.Law("K", 1.0, {"k_ad": 0.0})) > 1.1
    big = dict(c.PLANT, C_series=10 * c.PLANT["C_series"])
    big_nom = dict(c.NOMINAL, C_series=10 * c.NOMINAL["C_series"])
    assert c.spectral_radius(5000.0, c.Law("K"), plant=big, nominal=big_nom) < 1
    assert c.spectral_radius(5000.0, c.Law("PI"), plant=big, nominal=big_nom) < 1


def test_the_boundary_is_finite_and_moves_the_way_the_theory_says():
    without = [c.largest_stable_gain(f) for f in (10e3, 15e3, 20e3)]
    delayed = [c.largest_stable_gain(f, delay=True) for f in (10e3, 15e3, 20e3)]
    # finite, above the default gain at 10 kHz, and rising with the carrier
    assert 4 < without[0] < without[1] < without[2] < 100
    # a sample of delay lowers it at every carrier, at least by the single channel's factor 2
    for w, d in zip(without, delayed):
        assert d <= 0.5 * w, (w, d)
    # K = 4 at the default carrier: stable without the delay, unstable with it
    assert c.spectral_radius(10e3, c.Law("K")) < 1 < c.spectral_radius(10e3, c.Law("K"), delay=True)
