"""hpfc-fmi3.fmu on its three platforms: tests/fmi3/master.c, an FMI 3.0 master of our own
in C, compiled for each - gcc for x86_64-linux, aarch64-linux-gnu-gcc run under
qemu-aarch64, mingw run under Wine - runs scenario 1 (FT-C, centralised and decentralised)
against binaries/<platform>/ of the unzipped FMU. P_r, Q_r and v_dc agree with
x86_64-linux within 1e-9 on both, and each platform's saved and deserialised FMU state
steps on bit for bit (the master checks it).

Needs the cross-built libraries in the FMU (scripts/build-aarch64, scripts/build-win64) and
the tools (Debian: gcc-aarch64-linux-gnu, qemu-user, gcc-mingw-w64-x86-64, wine); without
them each platform's tests skip with the reason, unless HPFC_REQUIRE_FMI3_PLATFORMS=1
(scripts/fmi3-platforms-check sets it), when they fail.
"""

import os
import shutil
import subprocess
import zipfile

import numpy as np
import pytest

import hpfc_testlib as lib

FMU = lib.REPO / "target" / "fmu" / "hpfc-fmi3.fmu"
MASTER = lib.REPO / "tests" / "fmi3" / "master.c"
SHIM = lib.REPO / "tests" / "win64" / "bcryptprimitives_shim.c"
TOL = 1e-9
TIMEOUT = 900
REQUIRED = os.environ.get("HPFC_REQUIRE_FMI3_PLATFORMS") == "1"
CASES = {"centralised": "false", "decentralised": "true"}

# platform: (library in the FMU, tools it needs)
PLATFORMS = {
    "x86_64-linux": ("binaries/x86_64-linux/hpfc.so", ["gcc"]),
    "aarch64-linux": ("binaries/aarch64-linux/hpfc.so", ["aarch64-linux-gnu-gcc", "qemu-aarch64"]),
    "x86_64-windows": ("binaries/x86_64-windows/hpfc.dll", ["x86_64-w64-mingw32-gcc", "wine"]),
}


def missing(platform):
    """Why `platform` cannot be checked here, or None."""
    library, tools = PLATFORMS[platform]
    for tool in tools:
        if shutil.which(tool) is None:
            return f"{tool} not found"
    if not FMU.is_file():
        return f"{FMU} not built"
    if library not in zipfile.ZipFile(FMU).namelist():
        script = "scripts/build-aarch64" if "aarch64" in platform else "scripts/build-win64"
        return f"{FMU.name} has no {library}: run {script}"
    return None


def need(platform):
    why = missing(platform)
    if why:
        if REQUIRED:
            pytest.fail(f"HPFC_REQUIRE_FMI3_PLATFORMS=1 but {platform} cannot run: {why}", pytrace=False)
        pytest.skip(why)


def run(cmd, env=None):
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, env=env,
                          timeout=TIMEOUT)
    return proc.returncode, proc.stdout, proc.stderr


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    d = tmp_path_factory.mktemp("fmi3-platforms")
    zipfile.ZipFile(FMU).extractall(d / "fmu")
    (d / "scenario1_input.csv").write_bytes(lib.scenario_csv_bytes(FMU))
    return d


@pytest.fixture(scope="module")
def wine_env(work):
    env = dict(os.environ)
    env.update(WINEPREFIX=str(work / "wineprefix"), WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
    env.pop("DISPLAY", None)
    yield env
    if shutil.which("wineserver"):
        try:
            subprocess.run(["wineserver", "-w"], env=env, timeout=120, check=False)
        except subprocess.TimeoutExpired:
            subprocess.run(["wineserver", "-k"], env=env, timeout=60, check=False)


def windows_path(p):
    return "Z:" + str(p).replace("/", "\\")


@pytest.fixture(scope="module")
def outputs(work, wine_env):
    """{(platform, case): (returncode, stderr, recorded array or None)}, for the platforms
    that can run here."""
    flags = ["-O2", "-std=c11", "-Wall", "-Wextra"]
    results = {}
    for platform in PLATFORMS:
        if missing(platform):
            continue
        d = work / platform
        d.mkdir()
        if platform == "x86_64-windows":
            exe = d / "master.exe"
            build = [["x86_64-w64-mingw32-gcc", *flags, "-o", exe, MASTER],
                     ["x86_64-w64-mingw32-gcc", "-shared", "-O2", "-o", d / "bcryptprimitives.dll", SHIM, "-ladvapi32"]]
        else:
            exe = d / "master"
            cc = "gcc" if platform == "x86_64-linux" else "aarch64-linux-gnu-gcc"
            build = [[cc, *flags, "-D_POSIX_C_SOURCE=200809L", "-o", exe, MASTER, "-ldl"]]
        for cmd in build:
            rc, out, err = run(cmd)
            assert rc == 0, f"{cmd}: {err[-3000:]}"
        for case, observer in CASES.items():
            out_csv = d / f"{case}.csv"
            args = [work / "fmu", work / "scenario1_input.csv", out_csv,
                    "--set", "controller=1", "--set", f"observer={observer}"]
            env = None
            if platform == "x86_64-windows":
                cmd, env = ["wine", exe, *map(windows_path, args[:3]), *args[3:]], wine_env
            elif platform == "aarch64-linux":
                cmd = ["qemu-aarch64", "-L", "/usr/aarch64-linux-gnu", exe, *args]
            else:
                cmd = [exe, *args]
            rc, _, err = run(cmd, env)
            data = np.genfromtxt(out_csv, delimiter=",", names=True) if rc == 0 else None
            results[(platform, case)] = (rc, err, data)
    return results


def result(outputs, platform, case):
    rc, err, data = outputs[(platform, case)]
    assert rc == 0, f"{platform} {case}: master exit status {rc}\n{err[-3000:]}"
    assert "step alike" in err, err[-2000:]
    for name in data.dtype.names:
        assert np.all(np.isfinite(data[name])), (platform, case, name)
    return data


@pytest.mark.parametrize("case", list(CASES))
def test_x86_64_linux_runs_scenario1_and_tracks(outputs, case):
    need("x86_64-linux")
    data = result(outputs, "x86_64-linux", case)
    assert len(data) == 7001
    # After the step to P* = 1.2 at 0.1 s the power follows it (a run that did nothing fails).
    k = int(np.searchsorted(data["time"], 0.25))
    assert abs(data["P_r"][k] - 1.2) < 0.05, data["P_r"][k]


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("platform", ["aarch64-linux", "x86_64-windows"])
def test_platform_matches_x86_64_linux(outputs, platform, case):
    need(platform)
    need("x86_64-linux")
    a, b = result(outputs, "x86_64-linux", case), result(outputs, platform, case)
    assert len(a) == len(b)
    np.testing.assert_allclose(a["time"], b["time"], rtol=0, atol=1e-12)
    diff = {n: float(np.max(np.abs(a[n] - b[n]))) for n in ("P_r", "Q_r", "v_dc")}
    print(f"{platform} {case}: max |difference| from x86_64-linux {diff}")
    assert all(d <= TOL for d in diff.values()), diff


def test_fmpy_lists_the_platforms_the_fmu_carries():
    """fmpy 0.3.32 names FMI 3.0's x86_64-linux and x86_64-windows by FMI 2.0's linux64 and
    win64, and does not look for aarch64-linux."""
    import fmpy

    if not FMU.is_file():
        pytest.skip(f"{FMU} not built")
    names = zipfile.ZipFile(FMU).namelist()
    fmpy_name = {"x86_64-linux": "linux64", "x86_64-windows": "win64"}
    carried = {fmpy_name[p] for p, (file, _) in PLATFORMS.items() if file in names and p in fmpy_name}
    assert "linux64" in carried
    assert set(fmpy.supported_platforms(str(FMU))) == carried
