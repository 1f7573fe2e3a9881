"""Reads the tables of a real `qzs sweep` as an analyst would (pyarrow, DuckDB).

Run: pytest tests/python  (after `cargo build --release -p qzs-cli`).
The binary is $QZS, else target/release/qzs. Without pyarrow/duckdb (or the
binary) the tests are skipped, unless CI=true, where they fail.
"""

import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
IN_CI = os.environ.get("CI", "").lower() == "true"


def _need(what, why):
    if IN_CI:
        pytest.fail(f"{what} is required in CI: {why}", pytrace=False)
    pytest.skip(f"{what} not available: {why}", allow_module_level=True)


try:
    import duckdb
    import pyarrow as pa
    import pyarrow.parquet as pq
except ImportError as e:  # pragma: no cover - depends on the machine
    _need("pyarrow and duckdb", f"{e} (pip install pyarrow duckdb)")

QZS = pathlib.Path(os.environ.get("QZS", ROOT / "target" / "release" / "qzs"))
SCHEMA_VERSION = "4"
META_KEYS = ["job_text", "job_hash", "engine_version", "git_commit", "schema_version"]

# Two small jobs: 2 × 2 designs × 3 f_p = 12 runs; f_p declared last, then first.
JOBS = {
    "fp_last": (
        """
[pedestrian]
transfer_s = 0.5
[grid]
"support.theta0_deg" = [30.0, 42.5]
"support.beta_s" = [0.8, 1.0]
"pedestrian.fp_hz" = [1.8, 2.0, 2.2]
""",
        4,
        3,
    ),
    "fp_first": (
        """
[pedestrian]
transfer_s = 0.5
[grid]
"pedestrian.fp_hz" = [1.8, 2.0, 2.2]
"support.theta0_deg" = [30.0, 42.5]
"support.beta_s" = [0.8, 1.0]
""",
        4,
        3,
    ),
}

RESPONSES = [
    "max_defl_m", "t_at_max_s", "max_flex_m", "max_acc_m_s2", "mtvv_acc_m_s2", "rms_defl_m", "rms_acc_m_s2",
    "max_stroke_left_m", "max_stroke_right_m", "max_support_force_left_n", "max_support_force_right_n",
]
WORST = [
    ("max_defl_m", "max_defl"), ("max_flex_m", "max_flex"), ("max_acc_m_s2", "max_acc"),
    ("mtvv_acc_m_s2", "mtvv_acc"), ("rms_defl_m", "rms_defl"), ("rms_acc_m_s2", "rms_acc"),
    ("max_stroke_left_m", "max_stroke_left"), ("max_stroke_right_m", "max_stroke_right"),
    ("max_support_force_left_n", "max_support_force_left"),
    ("max_support_force_right_n", "max_support_force_right"),
]
DERIVED = ["k_v_n_per_m", "k_h_n_per_m", "beta_s", "k_v_right_n_per_m", "k_h_right_n_per_m", "beta_s_right"]
STATUS = pa.dictionary(pa.uint8(), pa.string())
# Error control's columns (schema 3), in runs and designs.
ACCURACY = [("steps_per_period", pa.uint32()), ("est_rel_err", pa.float64()), ("tolerance_met", pa.bool_())]

# Expected schemas for axes theta0_deg (column) and beta_s (folded into the derived column).
RUNS_SCHEMA = (
    [("run_id", pa.uint64()), ("design_id", pa.uint64()), ("theta0_deg", pa.float64()), ("fp_hz", pa.float64())]
    + [(d, pa.float64()) for d in DERIVED + ["speed_m_per_s"]]
    + [(r, pa.float64()) for r in RESPONSES]
    + [("status", STATUS), ("error", pa.string())]
    + ACCURACY
)
DESIGNS_SCHEMA = (
    [("design_id", pa.uint64()), ("theta0_deg", pa.float64())]
    + [(d, pa.float64()) for d in DERIVED]
    + [("design_status", STATUS)]
    + [(b, pa.bool_()) for b in ["equilibrium_found", "stable", "negative_stiffness_in_stroke", "admissible"]]
    + [(f, pa.float64()) for f in ["k_lin_left_n_per_m", "k_lin_right_n_per_m", "z_s_left_m", "z_s_right_m",
                                    "f1_hz", "f2_hz", "f3_hz", "f4_hz"]]
    + [("frequencies_hz", pa.list_(pa.float64()))]
    + [c for r, stem in WORST for c in ((f"worst_{r}", pa.float64()), (f"fp_at_worst_{stem}_hz", pa.float64()))]
    + [("comfort_class", pa.string())]
    + [(c, pa.uint32()) for c in ["runs_total", "runs_ok", "runs_unstable", "runs_no_equilibrium",
                                  "runs_stroke_exceeded", "runs_diverged", "runs_tolerance_not_met"]]
    + [("all_ok", pa.bool_())]
    + ACCURACY
    # The crowd check (schema 3; null without [crowd]), docs/crowd.md.
    + [("crowd_traffic_class", pa.string()), ("crowd_density_p_per_m2", pa.float64()),
       ("crowd_design_status", pa.string()), ("crowd_max_acc_m_s2", pa.float64()),
       ("crowd_mode", pa.uint32()), ("crowd_f_hz", pa.float64()), ("crowd_at_x_m", pa.float64()),
       ("crowd_comfort_class", pa.string())]
    + [(c, pa.float64()) for c in ["crowd_k_lin_left_n_per_m", "crowd_k_lin_right_n_per_m",
                                   "crowd_z_s_left_m", "crowd_z_s_right_m"]]
)


@pytest.fixture(scope="module", params=sorted(JOBS))
def sweep(request, tmp_path_factory):
    if not QZS.exists():
        _need(f"the qzs binary ({QZS})", "build it with `cargo build --release -p qzs-cli` or set QZS")
    text, designs, fps = JOBS[request.param]
    tmp = tmp_path_factory.mktemp(request.param)
    job = tmp / "job.toml"
    job.write_text(text)
    out = tmp / "out"
    run = subprocess.run([str(QZS), "sweep", str(job), "--out", str(out)], capture_output=True, text=True)
    assert run.returncode == 0, f"qzs sweep failed ({run.returncode}):\n{run.stdout}\n{run.stderr}"
    if not (out / "runs.parquet").exists():
        red = subprocess.run([str(QZS), "reduce", str(out)], capture_output=True, text=True)
        assert red.returncode == 0, f"qzs reduce failed ({red.returncode}):\n{red.stdout}\n{red.stderr}"
    return out, designs, fps


def _schema_of(path):
    return [(f.name, f.type) for f in pq.read_schema(path)]


def test_columns_and_types_as_documented(sweep):
    out, _, _ = sweep
    assert _schema_of(out / "runs.parquet") == RUNS_SCHEMA
    assert _schema_of(out / "designs.parquet") == DESIGNS_SCHEMA


def test_row_counts_equal_the_grid(sweep):
    out, designs, fps = sweep
    runs = pq.read_table(out / "runs.parquet")
    des = pq.read_table(out / "designs.parquet")
    assert runs.num_rows == designs * fps
    assert des.num_rows == designs
    ids = runs.column("run_id").to_pylist()
    assert ids == list(range(designs * fps)), "runs sorted by run id, no gaps"
    assert des.column("design_id").to_pylist() == list(range(designs))
    assert set(runs.column("status").to_pylist()) <= {"ok", "unstable", "no_equilibrium", "stroke_exceeded",
                                                       "diverged", "tolerance_not_met"}


LADDER = [5, 6, 8, 10, 12, 16, 20, 24, 32, 40, 48, 64, 80, 96, 128, 160, 192, 256]


def test_every_integrated_run_records_its_error_control(sweep):
    """Error control (docs/numerics.md): every ok run names a step count of the ladder and
    an estimate within solver.rtol (the default 1e-6); a design's columns are its runs'."""
    out, _, _ = sweep
    con = duckdb.connect()
    rtol = 1e-6
    bad = con.sql(
        f"""select run_id, steps_per_period, est_rel_err, tolerance_met
            from read_parquet('{out}/runs.parquet')
            where status = 'ok' and (tolerance_met is not true or est_rel_err > {rtol}
                                     or steps_per_period not in {tuple(LADDER)})"""
    ).fetchall()
    assert bad == [], f"ok runs without a met tolerance: {bad[:5]}"
    not_integrated = con.sql(
        f"""select count(*) from read_parquet('{out}/runs.parquet')
            where status in ('unstable', 'no_equilibrium') and steps_per_period is not null"""
    ).fetchall()[0][0]
    assert not_integrated == 0
    mismatch = con.sql(
        f"""select d.design_id from read_parquet('{out}/designs.parquet') d
            join (select design_id, max(steps_per_period) m, bool_and(tolerance_met) t
                  from read_parquet('{out}/runs.parquet') group by design_id) r using (design_id)
            where d.steps_per_period is distinct from r.m or d.tolerance_met is distinct from r.t"""
    ).fetchall()
    assert mismatch == [], f"designs whose error control is not their runs': {mismatch[:5]}"


def test_worst_case_is_the_max_over_runs(sweep):
    out, _, _ = sweep
    con = duckdb.connect()
    for r, stem in WORST:
        bad = con.sql(
            f"""
            with agg as (
              select design_id, max({r}) as m from read_parquet('{out}/runs.parquet') group by design_id),
            argmax as (
              select r.design_id, min(r.fp_hz) as fp from read_parquet('{out}/runs.parquet') r
              join agg using (design_id) where r.{r} = agg.m group by r.design_id)
            select d.design_id, d.worst_{r}, agg.m, d.fp_at_worst_{stem}_hz, argmax.fp
            from read_parquet('{out}/designs.parquet') d
            join agg using (design_id) left join argmax using (design_id)
            where d.worst_{r} is distinct from agg.m or d.fp_at_worst_{stem}_hz is distinct from argmax.fp
            """
        ).fetchall()
        assert bad == [], f"worst_{r} differs from the max over runs: {bad}"
    counts = con.sql(
        f"""select d.design_id from read_parquet('{out}/designs.parquet') d
            join (select design_id, count(*) n, count(*) filter (where status = 'ok') ok
                  from read_parquet('{out}/runs.parquet') group by design_id) c using (design_id)
            where d.runs_total != c.n or d.runs_ok != c.ok or d.all_ok != (c.n = c.ok)"""
    ).fetchall()
    assert counts == []


def test_metadata_present(sweep):
    out, _, _ = sweep
    for name in ["runs.parquet", "designs.parquet"]:
        meta = {k.decode(): v.decode() for k, v in pq.read_metadata(out / name).metadata.items()}
        for key in META_KEYS:
            assert key in meta, f"{name}: metadata key {key} missing"
        assert meta["schema_version"] == SCHEMA_VERSION
        assert meta["job_text"].strip()
        assert len(meta["job_hash"]) == 64


def test_chunks_are_queryable_with_duckdb(sweep):
    out, designs, fps = sweep
    n, d = duckdb.sql(
        f"select count(*), count(distinct design_id) from read_parquet('{out}/chunks/*.parquet')"
    ).fetchall()[0]
    assert (n, d) == (designs * fps, designs)
    same = duckdb.sql(
        f"""select count(*) from read_parquet('{out}/chunks/*.parquet') c
            join read_parquet('{out}/runs.parquet') r using (run_id)
            where c.max_defl_m is not distinct from r.max_defl_m and c.status = r.status"""
    ).fetchall()[0][0]
    assert same == designs * fps


def test_an_axis_value_is_found_by_equality(tmp_path):
    """`WHERE beta_s = 0.9` finds every design swept at β_s = 0.9 (the folded column holds
    the value given, not k_h/k_h,QZSS recomputed: at θ0 = 42.5° that was 0.8999999999999999)."""
    if not QZS.exists():
        _need(f"the qzs binary ({QZS})", "build it with `cargo build --release -p qzs-cli` or set QZS")
    betas = [0.7, 0.8, 0.85, 0.9, 0.95, 1.0]
    job = tmp_path / "job.toml"
    job.write_text(
        f"""
[pedestrian]
load_model = "force"
[grid]
"support.theta0_deg" = [30.0, 42.5, 60.0]
"support.beta_s" = {betas}
"pedestrian.fp_hz" = [2.0]
"""
    )
    out = tmp_path / "out"
    run = subprocess.run([str(QZS), "sweep", str(job), "--out", str(out), "--progress", "quiet"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    for table in ["designs", "runs"]:
        for b in betas:
            (n,) = duckdb.sql(f"select count(*) from '{out}/{table}.parquet' where beta_s = {b}").fetchall()[0]
            assert n == 3, f"{table}: {n} of 3 rows at beta_s = {b}"


def test_chunks_are_queryable_while_the_sweep_runs(tmp_path):
    """An analyst can query the committed chunks of a sweep that is still going."""
    import signal
    import time

    if not QZS.exists():
        _need(f"the qzs binary ({QZS})", "build it with `cargo build --release -p qzs-cli` or set QZS")
    job = tmp_path / "long.toml"
    job.write_text(
        """
[pedestrian]
load_model = "force"
[grid]
"support.theta0_deg" = { from = 20.0, to = 60.0, count = 40 }
"support.beta_s" = { from = 0.7, to = 1.0, count = 10 }
"pedestrian.fp_hz" = { from = 1.5, to = 3.0, count = 20 }
"""
    )
    out = tmp_path / "live"
    proc = subprocess.Popen(
        [str(QZS), "sweep", str(job), "--out", str(out), "--threads", "1", "--chunk-runs", "20", "--progress", "quiet"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.time() + 60
        while len(list((out / "chunks").glob("*.parquet"))) < 3:
            assert proc.poll() is None, "the sweep ended before three chunks were committed"
            assert time.time() < deadline, "no chunk committed within 60 s"
            time.sleep(0.02)
        n, d, bad = duckdb.sql(
            f"""select count(*), count(distinct design_id), count(*) filter (where status is null)
                from read_parquet('{out}/chunks/*.parquet')"""
        ).fetchall()[0]
        still_running = proc.poll() is None
        assert n >= 60 and n % 20 == 0 and d == n // 20 and bad == 0, (n, d, bad)
        assert still_running, "the query must have run while the sweep was going"
        assert not (out / "runs.parquet").exists()
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-v"]))
