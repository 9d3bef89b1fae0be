"""Scenario 2 of the report (paper 4.2): the two-bus network of examples/scenario2 with the
fault, both converter models, both modes; Figs. 8-11, verdicts F1-F5.

The runs need the network master (examples/scenario2/master.py), so they run in the
client process, not as Dask tasks (a remote worker has no copy of the repository).
"""

import math
import time

import numpy as np

from examples.scenario2 import figures as s2fig
from examples.scenario2 import master as m
from examples.scenario2 import network as nw

FAULTS = {"paper": nw.paper_fault, "deep": nw.deep_fault}
FINE_WINDOWS = ((0.16, 0.20), (0.26, 0.30))
FIG10_CYCLE = (0.26, 0.28)
THD_WINDOWS = {"pre-fault": (0.16, 0.20), "fault": (0.26, 0.30)}
IEEE519 = 0.05  # IEEE 519 current distortion limit (TDD, I_sc/I_L < 20, up to 69 kV)
MAX_HARMONIC = 50  # IEEE 519 counts harmonics up to the 50th
STOP = 0.4
FIGURES = {"fig8_sag.png": "Fig. 8", "fig9_dc.png": "Fig. 9", "fig10_u2.png": "Fig. 10",
           "fig11_i_sh2.png": "Fig. 11", "fig_fault_power.png": "P_r, Q_r"}


def run_all(cfg, fmu_path, log, progress=False):
    """All scenario-2 runs: FT-C for both faults, models and modes; the other controllers
    for the paper fault in the full mode. Returns (runs, info)."""
    names = m.fmu_variables(fmu_path)
    models = [1] + ([2] if "converter_model" in names else [])
    info = {"models": models, "network": nw.scenario_data().describe(), "quick": cfg.quick,
            "missing_model_2": "converter_model" not in names}
    controllers = ["FT-C"] if cfg.quick else list(m.CONTROLLERS)
    runs = []
    started = time.perf_counter()
    for model in models:
        for fkey, make in FAULTS.items():
            fault = make()
            for obs in (False, True):
                for ctrl in controllers if fkey == "paper" else ["FT-C"]:
                    r = m.run(converter_model=model, observer=obs, controller=m.CONTROLLERS[ctrl],
                              fault=fault, stop=STOP, fmu_path=fmu_path, fine_windows=FINE_WINDOWS,
                              progress=progress)
                    r.extra["fault_key"] = fkey
                    runs.append(r)
                    log(f"report: scenario 2 {r.label()}: {r.runtime_s:.2f} s"
                        + ("" if r.ok else f", {r.error}"))
                if not cfg.quick:  # FT-C again at the FMU's defaults, without the protections
                    r = m.run(converter_model=model, observer=obs, controller=1, fault=fault,
                              stop=STOP, fmu_path=fmu_path, protections=False)
                    r.extra.update(fault_key=fkey, variant=NO_PROTECTION)
                    runs.append(r)
                    log(f"report: scenario 2 {r.label()}: {r.runtime_s:.2f} s"
                        + ("" if r.ok else f", {r.error}"))
    info["wall"] = time.perf_counter() - started
    info["runs"] = len(runs)
    return runs, info


NO_PROTECTION = "no protections"


def key(r):
    """(model, mode, controller, fault, variant); variant "" = the FMU's defaults."""
    s = r.settings
    return (s["converter_model"], "decentralised" if s["observer"] else "centralised",
            m._name(s["controller"]), r.extra.get("fault_key", "paper"), r.extra.get("variant", ""))


def thd_of(r):
    out = {}
    for wname, (a, b) in THD_WINDOWS.items():
        if not len(r.table) or r.table["time"].iloc[-1] < b - 1e-9:
            continue
        for sig in ("i_sh2", "i"):
            vals = [m.thd(*m.window_samples(r, f"{sig}_{p}", a, b), max_harmonic=MAX_HARMONIC)
                    for p in "abc"]
            out[f"{sig}|{wname}"] = float(max(vals))
    return out


def analyse(runs):
    A = {}
    for r in runs:
        d = m.ride_through(r)
        d["runtime_s"] = r.runtime_s
        d["phase_source"] = r.phase_source
        d["f_carrier"] = r.settings.get("f_carrier")
        d["i_max"] = r.settings.get("i_max")
        if r.settings["converter_model"] == 2 and r.ok:
            d["thd"] = thd_of(r)
        A[key(r)] = d
    return A


def _ms(x):
    return "not restored" if x is None or not math.isfinite(x) else f"{x * 1e3:.3g} ms"


def _model(k):
    return {1: "average", 2: "NPC"}[k]


def short_error(text):
    """The FMU's own log message of an error (or the network's), without the call chain."""
    text = str(text)
    if "[ERROR] " in text:
        text = text.rsplit("[ERROR] ", 1)[1]
        text = text.split(": ", 1)[-1] if text.startswith("fmi2DoStep from") else text
    return text if len(text) <= 90 else text[:87] + "..."


def verdicts(A, info, fmt):
    """F1-F5: (verdict, detail) each; FT-C, paper fault, both modes, each available model."""
    V = {}
    models = info["models"]
    cases = [(mo, mode) for mo in models for mode in ("decentralised", "centralised")]

    def get(mo, mode, fault="paper", ctrl="FT-C"):
        return A.get((mo, mode, ctrl, fault, ""), {})

    def outcome(d):
        if not d.get("ok"):
            return f"error at {fmt(d.get('t_end'))} s: {short_error(d.get('error'))}"
        return None

    missing = ("; converter_model 2 not in this FMU: the switching model is not evaluated"
               if info["missing_model_2"] else "")

    # F1: P, Q restored
    parts, good = [], 0
    for mo, mode in cases:
        d = get(mo, mode)
        err = outcome(d)
        if err:
            parts.append(f"{_model(mo)} {mode}: {err}")
            continue
        t = max(d["t_restore_P"], d["t_restore_Q"])
        good += t <= 0.02
        parts.append(f"{_model(mo)} {mode}: {_ms(t)}")
    V["F1"] = (("reproduced" if good == len(cases) else "partly reproduced" if good else "not reproduced"),
               "paper fault from the two-bus network, FT-C: P_r within 1 % and Q_r within 0.01 pu of "
               "the pre-fault values after clearance in " + "; ".join(parts)
               + " (criterion one cycle, 20 ms)" + missing)

    # F2: v_dc through the sag
    parts, good = [], 0
    for mo, mode in cases:
        d = get(mo, mode)
        ok = d.get("ok") and d["vdc_min"] >= 0.8 and d["vdc_max"] <= 1.2
        good += bool(ok)
        txt = f"{_model(mo)} {mode}: v_dc {fmt(d.get('vdc_min'))}..{fmt(d.get('vdc_max'))}"
        if not d.get("ok"):
            txt += f", {outcome(d)}"
        parts.append(txt)
    deep = []
    for mo, mode in cases:
        d = get(mo, mode, "deep")
        if d:
            deep.append(f"{_model(mo)} {mode} {fmt(d.get('vdc_min'))}..{fmt(d.get('vdc_max'))}"
                        + ("" if d.get("ok") else f" ({outcome(d)})"))
    V["F2"] = (("reproduced" if good == len(cases) else "partly reproduced" if good else "not reproduced"),
               "; ".join(parts) + " (criterion +-20 % of v_dc* throughout)"
               + (f"; the deep fault (0.3 pu, not the paper's): v_dc {', '.join(deep)}" if deep else "")
               + missing)

    # F3: |i_sh2| increases during the fault
    parts, good, n = [], 0, 0
    for mo, mode in cases:
        d = get(mo, mode)
        if "i_sh2_fault" not in d or "i_sh2_pre" not in d:
            parts.append(f"{_model(mo)} {mode}: no fault samples")
            continue
        n += 1
        ratio = d["i_sh2_fault"] / d["i_sh2_pre"]
        good += ratio > 1.05 and bool(d.get("ok"))
        parts.append(f"{_model(mo)} {mode}: mean |i_sh2| {fmt(d['i_sh2_fault'])} in the fault against "
                     f"{fmt(d['i_sh2_pre'])} before ({ratio:.3g}x)" + ("" if d.get("ok") else " until the error"))
    V["F3"] = (("reproduced" if good == len(cases) else "partly reproduced" if good else "not reproduced"),
               "; ".join(parts) + " (criterion > 1.05x, run completed)" + missing)

    # F4: |i_sh2| back within 20 ms
    parts, good = [], 0
    for mo, mode in cases:
        d = get(mo, mode)
        err = outcome(d)
        if err:
            parts.append(f"{_model(mo)} {mode}: {err}")
            continue
        good += d["t_restore_i"] <= 0.02
        parts.append(f"{_model(mo)} {mode}: {_ms(d['t_restore_i'])}")
    V["F4"] = (("reproduced" if good == len(cases) else "partly reproduced" if good else "not reproduced"),
               "|i_sh2| back within 1 % of its pre-fault value after clearance: " + "; ".join(parts)
               + " (criterion 20 ms)" + missing)

    # F5: sinusoidal VSC2 current (THD against IEEE 519)
    if 2 not in models:
        V["F5"] = ("not available", "the FMU has no converter_model 2 (the switching model): the "
                                    "average model's currents have no harmonics to measure")
    else:
        parts, verdict_ok, any_ok = [], True, False
        fc = get(2, "decentralised").get("f_carrier") or get(2, "centralised").get("f_carrier")
        for mode in ("decentralised", "centralised"):
            d = get(2, mode)
            if not d.get("ok") or "thd" not in d:
                parts.append(f"{mode}: {outcome(d) or 'no THD window'}")
                verdict_ok = False
                continue
            t = d["thd"]
            for wname in THD_WINDOWS:
                a, b = t.get(f"i_sh2|{wname}"), t.get(f"i|{wname}")
                ok = a is not None and b is not None and a < IEEE519 and b < IEEE519
                verdict_ok &= ok
                any_ok |= ok
                parts.append(f"{mode} {wname}: THD i_sh2 {100 * a:.3g} %, line current i {100 * b:.3g} %")
        V["F5"] = (("reproduced" if verdict_ok else "partly reproduced" if any_ok else "not reproduced"),
                   f"NPC model at the FMU's default carrier f_carrier = {fc:g} Hz (docs/model.md section 2.2 says "
                   "2 kHz), paper fault, FT-C, harmonics 2-50, worst "
                   "phase, over two cycles before the fault (0.16-0.20 s) and the fault's last two "
                   "(0.26-0.30 s): " + "; ".join(parts) + " (IEEE 519 limit 5 %)")
    return V


def figures(out, runs, do):
    """The report's scenario-2 figures through report.make_figures' `do` (placeholders on
    failure). Figs. 8, 9 and P, Q show FT-C's runs; Figs. 10-11 the featured run."""
    ftc = [r for r in runs if r.settings["controller"] == 1 and not r.extra.get("variant")]
    do("fig8_sag.png", s2fig.fig8_voltage, ftc)
    do("fig9_dc.png", s2fig.fig9_dc, ftc)
    do("fig10_u2.png", s2fig.fig10_leg_voltages, ftc, FIG10_CYCLE)
    do("fig11_i_sh2.png", s2fig.fig11_currents, ftc)
    do("fig_fault_power.png", s2fig.fig_power, ftc)


def index_section(w, A, info, runs, fmt, md_table):
    w("## Scenario 2 (paper 4.2): the fault in the two-bus network, Figs. 8-11\n")
    w("The paper's Fig. 1 system as docs/model.md section 2.2 describes it (examples/scenario2): sources behind "
      "reactances, two parallel lines, the HPFC (the FMU) on the first, a three-phase fault through "
      "R_f at the middle of the second, 0.2-0.3 s (5 cycles). The master solves the phasor network "
      "every 1e-4 s communication step with the HPFC's injections (the currents it carried over the "
      "last step) and feeds the terminal voltages back; the sag, and its phase jump, follow from the "
      f"network. Network: {info['network']}. P* = {m.P_REF:g}, Q* = {m.Q_REF:g}. The paper's fault "
      "retains 0.5 pu at the HPFC's terminals (mean of |v_s|, |v_r|), a deeper one 0.3 pu. "
      + ("The switching model (converter_model = 2) is not in this FMU: only the average model runs. "
         if info["missing_model_2"] else
         "Both converter models: 1 average, 2 three-level NPC with PWM at the FMU's default carrier. ")
      + f"{info['runs']} runs, {info['wall']:.1f} s in the client process.\n")
    rows = []
    for r in runs:
        k = key(r)
        d = A[k]
        thd = d.get("thd", {})
        rows.append([_model(k[0]), k[1], k[2] + (f" ({k[4]})" if k[4] else ""), k[3], f"{r.settings['R_f']:.4f}",
                     "ok" if d["ok"] else f"error at {d['t_end']:.4f} s",
                     f"{fmt(d.get('v_s_fault'))}, {fmt(d.get('v_r_fault'))}",
                     f"{fmt(d.get('vdc_min'))}..{fmt(d.get('vdc_max'))}",
                     _ms(d.get("t_restore_P")), _ms(d.get("t_restore_Q")), _ms(d.get("t_restore_i")),
                     (f"{100 * thd['i_sh2|fault']:.3g} % / {100 * thd['i|fault']:.3g} %"
                      if "i_sh2|fault" in thd else "-")])
    w("Every run uses scenario 2's ride-through protections (examples/scenario2/master.py "
      "PROTECTIONS, the FMU's scenario::with_ride_through, docs/model.md section 5: "
      + ", ".join(f"{k} = {v:g}" for k, v in m.PROTECTIONS.items())
      + "; the FMU's defaults have none of them). The verdicts F1-F5 use FT-C. "
      + ("" if info.get("quick") else f"The rows marked '{NO_PROTECTION}' repeat FT-C at the FMU's defaults, "
         "for comparison. ")
      + "Restoration times count from the clearance until P_r stays within 1 % and Q_r within 0.01 pu "
        "of their means over the last cycle before the fault (|i_sh2| within 1 %) to the end, 0.4 s.\n")
    w(md_table(["model", "mode", "controller", "fault", "R_f [pu]", "run", "mean |v_s|, |v_r| in fault",
                "v_dc min..max", "P_r restored", "Q_r restored", "|i_sh2| restored",
                "THD i_sh2 / i in fault"], rows))
    kinds = {}
    for d in A.values():
        if d.get("error"):
            text = short_error(d["error"]).split(" (")[0]
            kinds[text] = kinds.get(text, 0) + 1
    if kinds:
        w("\nErrors (the FMU's or the network's message, count): "
          + "; ".join(f"{k} ({n})" for k, n in sorted(kinds.items())))
    w("")
    for name, title in FIGURES.items():
        w(f"![{title}]({name})\n")
