"""scripts/study.py on a reduced frequency set: every case of docs/study.md is on the page with both numbers.

Runs `python3 scripts/study.py --quick --out <tmp>/page.md` with the binary $QZS
(default target/release/qzs). Skips when pyarrow or the binary is missing,
unless CI=true (then it fails).
"""

import os
import re
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
QZS = os.environ.get("QZS", os.path.join(ROOT, "target", "release", "qzs"))
IN_CI = os.environ.get("CI", "").lower() == "true"

# Case id on the page -> the study's reported deflection (mm), as printed in docs/study.md.
CASES = {
    "4.1": "5.92", "4.2": "6.56", "4.3": "5.26",
    "5.1": "1.01", "5.2": "1.08", "5.3": "1.05", "5.4": "0.56", "5.5": "0.68",
    "5.6": "0.39", "5.7": "1.25", "5.8": "1.34", "5.9": "1.20",
    "6.1": "1.09", "6.2": "0.56",  # Table 6's two extra cases
    "8.1": "0.95",  # Table 8's optimized vertical springs
}
# Table 7 rows: row id on the page -> the study's deflection (mm).
MASS_ROWS = {
    "7/5.1 73.85 kg": "0.91", "7/5.1 55 kg": "0.67", "7/5.1 90 kg": "1.11",
    "7/5.4 73.85 kg": "0.56", "7/5.4 55 kg": "0.42", "7/5.4 90 kg": "0.68",
}


def _need(ok, why):
    if ok:
        return
    if IN_CI:
        pytest.fail(f"{why} (CI=true: required)")
    pytest.skip(why)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        _need(False, "pyarrow is not installed (pip install pyarrow)")
    _need(os.access(QZS, os.X_OK), f"no qzs binary at {QZS} (cargo build --release -p qzs-cli, or set QZS)")
    out = tmp_path_factory.mktemp("study") / "page.md"
    env = dict(os.environ, QZS=QZS)
    res = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "study.py"), "--quick", "--out", str(out)],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    return out.read_text()


def _table_rows(text, first_header):
    """Rows (header -> cell) of the markdown table whose header row starts with `| first_header |`."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith(f"| {first_header} |"):
            header = [c.strip() for c in line.strip("|").split("|")]
            rows = []
            for row in lines[i + 2:]:
                if not row.startswith("|"):
                    break
                rows.append(dict(zip(header, (c.strip() for c in row.strip("|").split("|")))))
            return header, rows
    raise AssertionError(f"no table starting with | {first_header} |")


def _is_number(cell):
    return re.fullmatch(r"[-+]?\d+(\.\d+)?", cell) is not None


def test_every_case_has_the_study_number_and_qzs_numbers(page):
    header, rows = _table_rows(page, "case | table")
    by_id = {r["case"]: r for r in rows}
    for cid, reported in CASES.items():
        assert cid in by_id, f"case {cid} missing from the page"
        row = by_id[cid]
        assert row["study mm"] == reported, (cid, row)
        for col in ("qzs total mm", "bending mm", "stroke mm", "acc m/s²"):
            assert _is_number(row[col]), (cid, col, row[col])
        assert float(row["qzs total mm"]) > 0.0
        # The total includes the bending part.
        assert float(row["qzs total mm"]) >= float(row["bending mm"]) * 0.999


def test_every_mass_row_has_the_study_number_and_a_qzs_number(page):
    _header, rows = _table_rows(page, "row | case")
    by_id = {r["row"]: r for r in rows}
    for rid, reported in MASS_ROWS.items():
        assert rid in by_id, f"Table 7 row {rid} missing"
        assert by_id[rid]["study mm"] == reported
        assert _is_number(by_id[rid]["qzs total mm"])


def test_page_judges_the_study_conclusions_with_numbers(page):
    assert "## The study's conclusions: supported or not" in page
    section = page.split("## The study's conclusions: supported or not", 1)[1].split("\n## ", 1)[0]
    items = [line for line in section.splitlines() if re.match(r"\d+\. ", line)]
    assert len(items) >= 8
    for line in items:
        assert re.search(r"\*\*(supported|partly supported|not supported)\*\*", line), line
        assert re.search(r"\d+\.\d+", line), line
    assert "docs/model.md §8" in page
    for heading in ("## Ranking of the support types", "## 4 modes against 20", "## The study's design search"):
        assert heading in page


def test_quick_worst_cases_do_not_exceed_the_committed_full_page(page):
    """The quick frequency sets are subsets of the full ones (1.5–3.0 Hz step 0.75 of step
    0.03; 1.5–12 Hz step 1.5 of step 0.05), so each case's worst deflection on the quick
    page can only be at most the one on the committed docs/study-comparison.md (same model,
    same engine): a larger value means the sweep, the reduction or the committed page is wrong.
    The slack covers the pages' rounding to 0.01 mm and the solver's tolerance."""
    with open(os.path.join(ROOT, "docs", "study-comparison.md"), encoding="utf-8") as f:
        committed = f.read()
    _h, full_rows = _table_rows(committed, "case | table")
    _h, quick_rows = _table_rows(page, "case | table")
    full = {r["case"]: r for r in full_rows}
    compared = 0
    for r in quick_rows:
        if r["case"] not in full:
            continue
        for col in ("qzs total mm", "bending mm", "stroke mm"):
            q, f_ = float(r[col]), float(full[r["case"]][col])
            assert q <= f_ * (1 + 1e-4) + 0.006, (r["case"], col, q, f_)
        compared += 1
    assert compared == len(CASES), (compared, sorted(full))
