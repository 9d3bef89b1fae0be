"""modelDescription.xml: validity (fmpy, fmutool) and the interface names of the interface names of the specification, kept in the variable table."""

import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import fmpy
import pytest
from fmpy.validation import validate_fmu

PLANT_PARAMS = ("R_sh1", "X_sh1", "R_sh2", "X_sh2", "R_line", "X_line", "X_dc", "C_series")
OTHER_PARAMS = (
    "f_nominal", "mu", "rho", "beta", "alpha", "eps", "g_m", "Kp1", "Ki1", "Kp2", "Ki2",
    "Kp_dc", "Ki_dc", "v_dc_ref", "k_ad", "tau_f", "rho_x", "rho_th", "m_obs", "u_max",
)
INPUTS = ("Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle", "P_ref", "Q_ref", "Qsh1_ref")
OUTPUTS = (
    "P_r", "Q_r", "P_s", "Q_s",
    "i_d", "i_q", "i_sh1d", "i_sh1q", "i_sh2d", "i_sh2q", "v_cd", "v_cq", "v_dc",
    "u1_d", "u1_q", "u2_d", "u2_q",
    "vr_hat_d", "vr_hat_q",
    "MISE_P", "MIAE_P", "MITAE_P", "MISE_Q", "MIAE_Q", "MITAE_Q",
)
# name -> (causality, type) for every name of the interface names of the specification, kept in the variable table
SECTION9 = {
    **{n: ("input", "Real") for n in INPUTS},
    **{n: ("output", "Real") for n in OUTPUTS},
    "controller": ("parameter", "Integer"),
    "observer": ("parameter", "Boolean"),
    "comm_delay": ("parameter", "Real"),
    "metric_t_start": ("parameter", "Real"),
    "metric_t_end": ("parameter", "Real"),
    **{f"{group}.{p}": ("parameter", "Real") for group in ("plant", "nominal") for p in PLANT_PARAMS},
    **{n: ("parameter", "Real") for n in OTHER_PARAMS},
}
# start values fixed by section 9 (inputs) and section 8 (scenario 1 at t = 0)
STARTS = {
    "Vs_mag": 1.0, "Vs_angle": 0.0, "Vr_mag": 1.0, "Vr_angle": math.radians(5.0),
    "P_ref": 0.8, "Q_ref": -0.5, "Qsh1_ref": 0.0,
}


@pytest.fixture(scope="module")
def md(fmu_path):
    return fmpy.read_model_description(str(fmu_path))


@pytest.fixture(scope="module")
def variables(md):
    return {v.name: v for v in md.modelVariables}


def test_fmpy_validation_finds_no_problem(fmu_path):
    problems = validate_fmu(str(fmu_path))
    assert problems == [], "fmpy.validation.validate_fmu:\n" + "\n".join(problems)


def test_is_fmi2_cosimulation(md):
    assert md.fmiVersion == "2.0"
    assert md.coSimulation is not None
    assert md.coSimulation.modelIdentifier == "hpfc"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.defaultExperiment is not None
    assert float(md.defaultExperiment.startTime) == 0.0
    assert float(md.defaultExperiment.stopTime) == pytest.approx(0.7)
    assert float(md.defaultExperiment.stepSize) == pytest.approx(1e-4)


def test_every_variable_has_a_description(md):
    missing = [v.name for v in md.modelVariables if not (v.description or "").strip()]
    assert not missing, f"variables without description: {missing}"


def test_every_real_variable_has_a_defined_unit(md):
    defined = {u.name for u in md.unitDefinitions}
    no_unit = [v.name for v in md.modelVariables if v.type == "Real" and not v.unit]
    assert not no_unit, f"Real variables without unit: {no_unit}"
    undefined = sorted({v.unit for v in md.modelVariables if v.unit and v.unit not in defined})
    assert not undefined, f"units used but not in <UnitDefinitions>: {undefined}"


def test_angles_are_in_rad(variables):
    for name in ("Vs_angle", "Vr_angle"):
        assert variables[name].unit == "rad", name


@pytest.mark.parametrize("name", sorted(SECTION9))
def test_section9_name_present(variables, name):
    assert name in variables, f"{name} (the interface names of the specification, kept in the variable table) missing from modelDescription.xml"
    causality, kind = SECTION9[name]
    v = variables[name]
    assert v.causality == causality, f"{name}: causality {v.causality}, expected {causality}"
    assert v.type == kind, f"{name}: type {v.type}, expected {kind}"


def test_section9_start_values(variables):
    for name, start in STARTS.items():
        assert float(variables[name].start) == pytest.approx(start, abs=1e-15), name
    assert int(variables["controller"].start) == 1
    assert str(variables["observer"].start).lower() in ("true", "1")
    assert float(variables["metric_t_start"].start) == pytest.approx(0.3)
    assert float(variables["metric_t_end"].start) == pytest.approx(0.7)


def test_estimation_error_outputs_present(variables):
    for name in ("vr_err_d", "vr_err_q"):
        assert name in variables and variables[name].causality == "output", name


def _fmutool():
    exe = Path(sys.executable).parent / "fmutool"
    if exe.is_file():
        return str(exe)
    found = shutil.which("fmutool")
    if found is None:
        pytest.fail("fmutool (fmu-manipulation-toolbox) not found next to "
                    f"{sys.executable} nor on PATH; run scripts/ensure-venv", pytrace=False)
    return found


def test_fmutool_check_reports_no_error_or_warning(fmu_path):
    proc = subprocess.run(
        [_fmutool(), "-input", str(fmu_path), "-check"],
        capture_output=True, text=True, timeout=120,
    )
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"fmutool -check exited with {proc.returncode}:\n{log}"
    # fmutool logs "LEVEL    | message"
    flagged = [line for line in log.splitlines()
               if re.match(r"\s*(WARNING|ERROR|CRITICAL|FATAL)\b", line)]
    assert not flagged, "fmutool -check:\n" + "\n".join(flagged)
    assert "compliant with FMI-2.0" in log, log
    assert "No semantic error" in log, log
