"""scripts/report in its reduced mode (--quick) writes every promised file and one verdict
line per claim (report_tool/claims.py). About 30-60 s: a LocalCluster of 2 workers runs
about 60 short FMU simulations, and examples/ieee30 runs 1 s of wind if it is present.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from report_tool import PROMISED_FILES  # noqa: E402
from report_tool.claims import CLAIM_IDS, VERDICTS  # noqa: E402

VERDICT_RE = "|".join(re.escape(v) for v in VERDICTS)


@pytest.fixture(scope="module")
def quick_report(fmu_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    proc = subprocess.run(
        [str(REPO / "scripts" / "report"), "--quick", "--out", str(out), "--fmu", str(fmu_path),
         "--workers", "2", "--no-progress"],
        cwd=REPO, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, f"scripts/report --quick failed:\n{proc.stdout}\n{proc.stderr[-4000:]}"
    return out, proc


def test_every_promised_file_exists(quick_report):
    out, _ = quick_report
    missing = [n for n in PROMISED_FILES if not (out / n).is_file()]
    assert not missing, missing
    for name in PROMISED_FILES:
        if name.endswith(".png"):
            data = (out / name).read_bytes()
            assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000, name


def test_index_links_every_figure(quick_report):
    out, _ = quick_report
    index = (out / "index.md").read_text()
    for name in PROMISED_FILES:
        if name.endswith(".png"):
            assert f"]({name})" in index, name


def test_one_verdict_line_per_claim(quick_report):
    out, _ = quick_report
    index = (out / "index.md").read_text()
    for cid in CLAIM_IDS:
        lines = [x for x in index.splitlines() if x.startswith(f"- **{cid}** ")]
        assert len(lines) == 1, (cid, lines)
        assert re.search(rf": \*\*({VERDICT_RE})\*\* \(.+\)$", lines[0]), lines[0]
    claims = json.loads((out / "claims.json").read_text())
    assert [c["id"] for c in claims] == CLAIM_IDS
    assert all(c["verdict"] in VERDICTS for c in claims)


def test_claims_are_evaluated(quick_report, fmu_path):
    """In the quick run every claim is decided from a simulation: 'not available' only for
    the IEEE 30-bus figure when examples/ieee30 is missing, and for the THD of the VSC2
    current (F5) when the FMU has no three-level model (converter_model)."""
    from fmpy import read_model_description

    out, _ = quick_report
    claims = {c["id"]: c for c in json.loads((out / "claims.json").read_text())}
    unavailable = [cid for cid, c in claims.items() if c["verdict"] == "not available"]
    allowed = {"H1"} if not (REPO / "examples" / "ieee30" / "run.py").is_file() else set()
    if "converter_model" not in {v.name for v in read_model_description(str(fmu_path)).modelVariables}:
        allowed.add("F5")
    assert set(unavailable) <= allowed, {cid: claims[cid]["detail"] for cid in unavailable}


def test_run_records_dask_wall_time_and_rate(quick_report):
    out, _ = quick_report
    results = json.loads((out / "results.json").read_text())
    names = [s["name"] for s in results["sweeps"]]
    assert "Monte Carlo" in names and "Fig. 12 beta/alpha" in names
    mc = next(s for s in results["sweeps"] if s["name"] == "Monte Carlo")
    assert mc["runs"] == 8 and mc["failed"] == 0 and mc["runs_per_s"] > 0
    index = (out / "index.md").read_text()
    assert "runs/s" in index and "LocalCluster" in index
