"""The crowd check's columns of designs.parquet, read as an analyst would (pyarrow, DuckDB).

A small sweep with a `crowd.traffic_class` axis; a sweep without `[crowd]` has the columns
all null. The binary is $QZS, else target/release/qzs; skipped without pyarrow/duckdb or
the binary, unless CI=true.
"""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
IN_CI = os.environ.get("CI", "").lower() == "true"
QZS = pathlib.Path(os.environ.get("QZS", ROOT / "target" / "release" / "qzs"))

try:
    import duckdb
    import pyarrow.parquet as pq
except ImportError as e:  # pragma: no cover - depends on the machine
    if IN_CI:
        pytest.fail(f"pyarrow and duckdb are required in CI: {e}", pytrace=False)
    pytest.skip(f"pyarrow/duckdb not available: {e}", allow_module_level=True)

CROWD_COLUMNS = [
    "crowd_traffic_class", "crowd_density_p_per_m2", "crowd_design_status", "crowd_max_acc_m_s2",
    "crowd_mode", "crowd_f_hz", "crowd_at_x_m", "crowd_comfort_class",
    "crowd_k_lin_left_n_per_m", "crowd_k_lin_right_n_per_m", "crowd_z_s_left_m", "crowd_z_s_right_m",
]

JOB = """
[pedestrian]
load_model = "force"
[grid]
"crowd.traffic_class" = ["TC1", "TC2"]
"support.kind" = ["rigid", "qzs"]
"support.beta_s" = [0.9]
"pedestrian.fp_hz" = [2.0, 2.4]
"""


def sweep(tmp_path, text):
    if not QZS.exists():
        if IN_CI:
            pytest.fail(f"{QZS} missing")
        pytest.skip(f"{QZS} missing (cargo build --release -p qzs-cli)")
    job = tmp_path / "job.toml"
    job.write_text(text)
    out = tmp_path / "out"
    r = subprocess.run([str(QZS), "sweep", str(job), "--out", str(out), "--progress", "quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out / "designs.parquet"


def test_crowd_columns_per_design(tmp_path):
    path = sweep(tmp_path, JOB)
    names = pq.read_schema(path).names
    assert names[-len(CROWD_COLUMNS):] == CROWD_COLUMNS
    rows = duckdb.sql(
        f"SELECT crowd_traffic_class, kind, crowd_design_status, crowd_mode, crowd_max_acc_m_s2, "
        f"crowd_at_x_m, crowd_comfort_class, crowd_k_lin_left_n_per_m FROM '{path}' ORDER BY design_id"
    ).fetchall()
    assert [r[0] for r in rows] == ["TC1", "TC1", "TC2", "TC2"]
    for cls, kind, status, mode, acc, x, comfort, k_lin in rows:
        if kind == "rigid":
            # Mode 1 of the loaded deck governs, at mid-span, well into CL4.
            assert (status, mode, x) == ("ok", 1, 25.0)
            assert acc > 2.5 and comfort == "CL4"
        else:
            assert status in ("ok", "stiffened", "softened", "unstable", "no_equilibrium", "stroke_exceeded")
            assert k_lin is None or k_lin >= 0.0
    # TC2 is denser than TC1: a larger peak on rigid supports.
    rigid = {r[0]: r[4] for r in rows if r[1] == "rigid"}
    assert rigid["TC2"] > rigid["TC1"]


def test_a_job_without_crowd_has_null_crowd_columns(tmp_path):
    path = sweep(tmp_path, '[grid]\n"support.beta_s" = [0.9]\n"pedestrian.fp_hz" = [2.0]\n')
    t = pq.read_table(path)
    for c in CROWD_COLUMNS:
        assert t.column(c).null_count == t.num_rows, c
