"""The win64 libraries of hpfc.fmu and twobus.fmu, checked by a master we did not write for
Linux: tests/win64/master.c, compiled with mingw and run under Wine against
binaries/win64/<id>.dll, and compiled with gcc against binaries/linux64/<id>.so.

Scenario 1 from the FMU's own input table (FT-C centralised and decentralised, the
three-level model for 0.1 s) gives P_r, Q_r, v_dc within 1e-9 on both platforms; an FMU state
serialised on either platform restores on the other; the DLLs export the 44 fmi2 functions
and the 75 fmi3 ones (the same library serves hpfc-fmi3.fmu) and nothing else and import only DLLs that Windows ships (README.md, "Windows").

Needs `wine`, `x86_64-w64-mingw32-gcc` and FMUs that carry win64 (scripts/build-win64);
without them the tests are skipped with the reason, unless HPFC_REQUIRE_WIN64=1
(scripts/win64-check sets it), when they fail. The Wine prefix is made in a temporary
directory, so no state of an earlier run is used.
"""

import os
import re
import shutil
import subprocess
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import hpfc_testlib as lib

TESTS_WIN64 = lib.REPO / "tests" / "win64"
FMU_DIR = lib.FMU_PATH.parent
TWOBUS_FMU = FMU_DIR / "twobus.fmu"
SSP = FMU_DIR / "scenario2.ssp"
MINGW_GCC = "x86_64-w64-mingw32-gcc"
MINGW_OBJDUMP = "x86_64-w64-mingw32-objdump"
TOL = 1e-9
# Generous: one 0.7 s run takes seconds natively; Wine's first start makes its prefix.
TIMEOUT = 900

# The functions FMI 2.0 defines (the standard's fmi2Functions.h): 34 common and
# Co-Simulation ones, and the 10 of Model Exchange.
FMI2_FUNCTIONS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal",
    "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger",
    "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate", "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives", "fmi2DoStep",
    "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus", "fmi2GetStringStatus",
    "fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates",
    "fmi2GetEventIndicators", "fmi2GetContinuousStates", "fmi2GetDerivatives",
    "fmi2GetNominalsOfContinuousStates",
}

# The DLLs the libraries may import: each ships with Windows 10 and later (KERNEL32, ntdll,
# msvcrt, USERENV, WS2_32, bcryptprimitives, and the API set of WaitOnAddress). No
# libgcc_s_seh-1.dll, libwinpthread-1.dll or other mingw runtime: libgcc is linked in.
# README.md's "Windows" section lists the same names (test_readme_lists_the_imports).
WINDOWS_DLLS = {
    "kernel32.dll", "ntdll.dll", "msvcrt.dll", "userenv.dll", "ws2_32.dll",
    "bcryptprimitives.dll", "api-ms-win-core-synch-l1-2-0.dll",
}

CASES = {
    # name: (--set arguments, stop time, step at which the state is taken, replay steps)
    "ftc_centralised": (["controller=1", "observer=false"], lib.STOP_TIME, 3500, 500),
    "ftc_decentralised": (["controller=1", "observer=true"], lib.STOP_TIME, 3500, 500),
    "three_level": (["controller=1", "observer=false", "converter_model=2"], 0.1, 500, 200),
}
PLATFORMS = ("linux64", "win64")


def _missing():
    """Why the check cannot run here, or None."""
    for tool in ("wine", "gcc", MINGW_GCC, MINGW_OBJDUMP):
        if shutil.which(tool) is None:
            return f"{tool} not found (Debian: wine, gcc-mingw-w64-x86-64)"
    for fmu, dll in ((lib.FMU_PATH, "hpfc.dll"), (TWOBUS_FMU, "twobus.dll")):
        if not fmu.is_file():
            return f"{fmu} not built"
        if f"binaries/win64/{dll}" not in zipfile.ZipFile(fmu).namelist():
            return f"{fmu.name} has no binaries/win64/{dll}: run scripts/build-win64"
    return None


MISSING = _missing()
REQUIRED = os.environ.get("HPFC_REQUIRE_WIN64") == "1"
pytestmark = pytest.mark.skipif(MISSING is not None and not REQUIRED, reason=str(MISSING))


@pytest.fixture(scope="module", autouse=True)
def _runnable():
    """With HPFC_REQUIRE_WIN64=1 each test fails, rather than skips, when it cannot run (and
    the rest of the suite still runs)."""
    if MISSING:
        pytest.fail(f"HPFC_REQUIRE_WIN64=1 but the win64 check cannot run: {MISSING}",
                    pytrace=False)


def run(cmd, env=None):
    """(returncode, stdout, stderr) of cmd, killed after TIMEOUT."""
    proc = subprocess.Popen([str(c) for c in cmd], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        out, err = proc.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        err += f"\n[test] killed after {TIMEOUT} s"
    return proc.returncode, out, err


def checked(cmd, env=None):
    rc, out, err = run(cmd, env)
    assert rc == 0, f"{' '.join(map(str, cmd))}: exit status {rc}\n{err[-4000:]}\n{out[-2000:]}"
    return out, err


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("win64")


@pytest.fixture(scope="module")
def unzipped(work):
    """platform-independent: {fmu name: unzipped directory}."""
    dirs = {}
    for fmu in (lib.FMU_PATH, TWOBUS_FMU):
        d = work / fmu.stem
        zipfile.ZipFile(fmu).extractall(d)
        dirs[fmu.stem] = d
    return dirs


@pytest.fixture(scope="module")
def masters(work):
    """{platform: master executable}; the Wine one with the test-only ProcessPrng shim
    (tests/win64/bcryptprimitives_shim.c) beside it."""
    linux = work / "linux64" / "master"
    win = work / "win64" / "master.exe"
    for d in (linux.parent, win.parent):
        d.mkdir()
    src = TESTS_WIN64 / "master.c"
    flags = ["-O2", "-std=c11", "-Wall", "-Wextra"]
    checked(["gcc", *flags, "-D_POSIX_C_SOURCE=200809L", "-o", linux, src, "-ldl"])
    checked([MINGW_GCC, *flags, "-o", win, src])
    checked([MINGW_GCC, "-shared", "-O2", "-o", win.parent / "bcryptprimitives.dll",
             TESTS_WIN64 / "bcryptprimitives_shim.c", "-ladvapi32"])
    return {"linux64": linux, "win64": win}


@pytest.fixture(scope="module")
def wine_env(work):
    env = dict(os.environ)
    env.update(WINEPREFIX=str(work / "wineprefix"), WINEDEBUG="-all",
               # no Mono or Gecko installer dialog when the prefix is made
               WINEDLLOVERRIDES="mscoree,mshtml=")
    env.pop("DISPLAY", None)
    yield env
    # The prefix's wineserver ends by itself a few seconds after its last client: wait,
    # and end it (only this prefix's) if it has not.
    try:
        subprocess.run(["wineserver", "-w"], env=env, timeout=120, check=False)
    except subprocess.TimeoutExpired:
        subprocess.run(["wineserver", "-k"], env=env, timeout=60, check=False)


def windows_path(p):
    """Wine's drive Z: is the Unix root."""
    return "Z:" + str(p).replace("/", "\\")


def master_cmd(platform, masters, fmu_dir, csv, out, args):
    """The command line of one master run; paths in the platform's own form."""
    conv = windows_path if platform == "win64" else str
    args = [conv(a) if isinstance(a, Path) else a for a in args]
    cmd = [masters[platform], conv(fmu_dir), conv(csv), conv(out), *args]
    return (["wine"] if platform == "win64" else []) + cmd


@pytest.fixture(scope="module")
def scenario_table(work):
    path = work / "scenario1_input.csv"
    path.write_bytes(lib.scenario_csv_bytes(lib.FMU_PATH))
    return path


@pytest.fixture(scope="module")
def twobus_table(work):
    """Constant injections of one pu through scenario 2's fault (0.2-0.3 s)."""
    path = work / "twobus_input.csv"
    path.write_text("time,P_s,Q_s,P_r,Q_r\n0,1.0,0.05,0.98,-0.02\n0.4,1.0,0.05,0.98,-0.02\n")
    return path


@pytest.fixture(scope="module")
def runs(work, unzipped, masters, wine_env, scenario_table, twobus_table):
    """{(case, platform): (returncode, stdout, stderr, csv, state blob, input dump)}: every
    case on both platforms, then each platform restoring the other's blob of
    ftc_centralised. Two processes at a time (the machine's cores)."""
    jobs = {}
    for case, (sets, stop, state_at, replay) in CASES.items():
        for platform in PLATFORMS:
            tag = f"{case}_{platform}"
            args = ["--stop", repr(stop), "--step", "1e-4", "--state-at", str(state_at),
                    "--replay", str(replay), "--save-state", work / f"{tag}.state",
                    "--dump-inputs", work / f"{tag}.inputs"]
            for s in sets:
                args += ["--set", s]
            jobs[(case, platform)] = (platform, unzipped["hpfc"], scenario_table,
                                      work / f"{tag}.csv", args)
    for platform in PLATFORMS:
        tag = f"twobus_{platform}"
        args = ["--stop", "0.4", "--step", "1e-4", "--state-at", "2500", "--replay", "500",
                "--record", "Vs_mag", "--record", "Vs_angle", "--record", "Vr_mag",
                "--record", "Vr_angle", "--record", "Vm_mag"]
        jobs[("twobus", platform)] = (platform, unzipped["twobus"], twobus_table,
                                      work / f"{tag}.csv", args)

    def go(key, job):
        platform, fmu_dir, csv, out, args = job
        env = wine_env if platform == "win64" else None
        rc, stdout, stderr = run(master_cmd(platform, masters, fmu_dir, csv, out, args), env)
        return key, (rc, stdout, stderr, out)

    results = {}
    # Make the Wine prefix once, before two processes race to make it: the master without
    # arguments prints its usage and exits with 2.
    rc, _, err = run(["wine", masters["win64"]], wine_env)
    assert rc == 2 and "usage" in err, f"wine cannot run the master: status {rc}\n{err[-3000:]}"
    with ThreadPoolExecutor(2) as pool:
        for key, value in pool.map(lambda kv: go(*kv), jobs.items()):
            results[key] = value
        restores = {}
        _, _, state_at, _ = CASES["ftc_centralised"]
        for platform, other in (("win64", "linux64"), ("linux64", "win64")):
            blob = work / f"ftc_centralised_{other}.state"
            args = ["--stop", repr(lib.STOP_TIME), "--step", "1e-4",
                    "--restore-state", blob, str(state_at)]
            for s in CASES["ftc_centralised"][0]:
                args += ["--set", s]
            restores[("restore", platform)] = (platform, unzipped["hpfc"], scenario_table,
                                               work / f"restore_{platform}.csv", args)
        for key, value in pool.map(lambda kv: go(*kv), restores.items()):
            results[key] = value
    return results


def load(runs, key):
    rc, stdout, stderr, out = runs[key]
    assert rc == 0, f"{key}: master exit status {rc}\n{stderr[-4000:]}\n{stdout[-1000:]}"
    data = np.genfromtxt(out, delimiter=",", names=True)
    for name in data.dtype.names:
        assert np.all(np.isfinite(data[name])), (key, name)
    return data


def max_difference(a, b, names):
    assert len(a) == len(b), f"{len(a)} rows against {len(b)}"
    assert np.allclose(a["time"], b["time"], rtol=0, atol=1e-12)
    return {n: float(np.max(np.abs(a[n] - b[n]))) for n in names}


# ---------------------------------------------------------------- the archives


@pytest.mark.parametrize("fmu,ident", [(lib.FMU_PATH, "hpfc"), (TWOBUS_FMU, "twobus")])
def test_fmu_carries_linux64_and_win64_and_nothing_else(fmu, ident):
    names = zipfile.ZipFile(fmu).namelist()
    binaries = sorted(n for n in names if n.startswith("binaries/"))
    assert binaries == [f"binaries/linux64/{ident}.so", f"binaries/win64/{ident}.dll"], binaries
    assert not any("bcryptprimitives" in n.lower() for n in names), "the Wine shim is test-only"


@pytest.mark.parametrize("fmu", [lib.FMU_PATH, TWOBUS_FMU])
def test_fmpy_lists_both_platforms(fmu):
    import fmpy

    assert set(fmpy.supported_platforms(str(fmu))) >= {"linux64", "win64"}


def test_ssp_carries_the_fmus_with_win64():
    with zipfile.ZipFile(SSP) as z:
        for fmu in (lib.FMU_PATH, TWOBUS_FMU):
            assert z.read(f"resources/{fmu.name}") == fmu.read_bytes(), fmu.name


# ---------------------------------------------------------------- the DLLs


def objdump(dll):
    out, _ = checked([MINGW_OBJDUMP, "-p", dll])
    return out


def exports(text):
    """Names of the export table ("[Ordinal/Name Pointer] Table" of objdump -p)."""
    m = re.search(r"\[Ordinal/Name Pointer\] Table\n(.*?)\n\s*\n", text, re.S)
    assert m, "objdump -p shows no export name table"
    return [line.split()[-1] for line in m.group(1).splitlines() if line.strip()]


def imports(text):
    return {m.lower() for m in re.findall(r"^\s*DLL Name: (\S+)", text, re.M)}


# The functions FMI 3.0 defines (the standard's fmi3Functions.h): the library serves the
# FMI 3.0 FMU (hpfc-fmi3.fmu, binaries/x86_64-windows) as well.
FMI3_FUNCTIONS = {
    "fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation", "fmi3InstantiateScheduledExecution", "fmi3FreeInstance",
    "fmi3EnterInitializationMode", "fmi3ExitInitializationMode", "fmi3EnterEventMode",
    "fmi3Terminate", "fmi3Reset",
    *(f"fmi3{io}{t}" for io in ("Get", "Set") for t in (
        "Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
        "UInt64", "Boolean", "String", "Binary", "Clock")),
    "fmi3GetNumberOfVariableDependencies", "fmi3GetVariableDependencies",
    "fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState", "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative",
    "fmi3EnterConfigurationMode", "fmi3ExitConfigurationMode",
    "fmi3GetIntervalDecimal", "fmi3GetIntervalFraction", "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction", "fmi3SetIntervalDecimal", "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal", "fmi3SetShiftFraction", "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode", "fmi3CompletedIntegratorStep", "fmi3SetTime",
    "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives", "fmi3GetEventIndicators",
    "fmi3GetContinuousStates", "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators", "fmi3GetNumberOfContinuousStates",
    "fmi3EnterStepMode", "fmi3GetOutputDerivatives", "fmi3DoStep",
    "fmi3ActivateModelPartition",
}


def test_the_fmi3_list_has_the_standards_75_functions():
    assert len(FMI3_FUNCTIONS) == 75


@pytest.mark.parametrize("ident", ["hpfc", "twobus"])
def test_dll_exports_exactly_the_fmi2_and_fmi3_functions(ident, unzipped):
    names = exports(objdump(unzipped[ident] / "binaries" / "win64" / f"{ident}.dll"))
    assert len(names) == len(set(names))
    want = FMI2_FUNCTIONS | FMI3_FUNCTIONS
    assert set(names) == want, (
        f"missing {sorted(want - set(names))}, extra {sorted(set(names) - want)}")


@pytest.mark.parametrize("ident", ["hpfc", "twobus"])
def test_dll_imports_only_dlls_windows_ships(ident, unzipped):
    found = imports(objdump(unzipped[ident] / "binaries" / "win64" / f"{ident}.dll"))
    assert "kernel32.dll" in found, found
    mingw = {d for d in found if d.startswith(("libgcc", "libwinpthread", "libstdc++"))}
    assert not mingw, f"mingw runtime DLLs imported (libgcc must be linked in): {mingw}"
    assert found <= WINDOWS_DLLS, f"imports beyond the documented list: {sorted(found - WINDOWS_DLLS)}"


def test_readme_lists_the_imports():
    readme = (lib.REPO / "README.md").read_text()
    section = readme.split("\n## Windows\n", 1)
    assert len(section) == 2, "README.md has no '## Windows' section"
    text = section[1].split("\n## ", 1)[0].lower()
    for dll in sorted(WINDOWS_DLLS):
        assert f"`{dll}`" in text, f"README's Windows section does not list {dll}"


# ---------------------------------------------------------------- the runs


@pytest.mark.parametrize("case", list(CASES))
def test_master_reads_the_same_inputs_on_both_platforms(case, runs, work):
    load(runs, (case, "linux64"))
    load(runs, (case, "win64"))
    a = (work / f"{case}_linux64.inputs").read_text()
    b = (work / f"{case}_win64.inputs").read_text()
    assert a.count("\n") > 3 and a == b, "the input table parses to other bits under mingw"


@pytest.mark.parametrize("case", list(CASES))
def test_win64_matches_linux64(case, runs):
    a, b = load(runs, (case, "linux64")), load(runs, (case, "win64"))
    stop = CASES[case][1]
    assert len(a) == round(stop / 1e-4) + 1
    # Not a trivial run: scenario 1's steps move P_r by tenths, the three-level model's
    # carrier ripple (before the first step at 0.1 s) by 7e-3.
    assert np.ptp(a["P_r"]) > 1e-3, np.ptp(a["P_r"])
    diff = max_difference(a, b, ("P_r", "Q_r", "v_dc"))
    print(f"{case}: max |win64 - linux64| {diff}")
    assert all(d <= TOL for d in diff.values()), f"{case}: {diff}"


def test_twobus_win64_matches_linux64(runs):
    a, b = load(runs, ("twobus", "linux64")), load(runs, ("twobus", "win64"))
    # The fault at 0.2-0.3 s drags the voltages down.
    assert np.ptp(a["Vm_mag"]) > 0.1
    diff = max_difference(a, b, ("Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle", "Vm_mag"))
    print(f"twobus: max |win64 - linux64| {diff}")
    assert all(d <= TOL for d in diff.values()), diff


@pytest.mark.parametrize("key", [(c, p) for c in (*CASES, "twobus") for p in PLATFORMS])
def test_state_replays_bit_for_bit(key, runs):
    rc, _, stderr, _ = runs[key]
    assert rc == 0, stderr[-4000:]
    for which in ("saved state", "deserialised state"):
        assert f"fmi2SetFMUstate of the {which} reproduced" in stderr, stderr[-2000:]


@pytest.mark.parametrize("platform,other", [("win64", "linux64"), ("linux64", "win64")])
def test_state_serialised_on_one_platform_restores_on_the_other(platform, other, runs):
    """The serialised state is the same bytes on both (little endian, bincode, no pointers):
    a linux64 state continues on win64 and back, as the saving platform would go on."""
    restored = load(runs, ("restore", platform))
    assert "restored" in runs[("restore", platform)][2]
    state_at = CASES["ftc_centralised"][2]
    for source in (other, platform):
        full = load(runs, ("ftc_centralised", source))[state_at:]
        diff = max_difference(restored, full, ("P_r", "Q_r", "v_dc"))
        print(f"{other} state on {platform} against {source}'s run: {diff}")
        assert all(d <= TOL for d in diff.values()), (source, diff)


def test_no_error_in_the_logs(runs):
    for key, (_, stdout, stderr, _) in runs.items():
        log = stdout + stderr
        for word in ("fmi2Error", "fmi2Fatal", "illegal call sequence", "status 3"):
            assert word not in log, f"{key}: '{word}' in the log:\n{log[-3000:]}"
