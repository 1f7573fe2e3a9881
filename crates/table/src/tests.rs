//! Tests of chunk files and the reducer on hand-made design outputs.

use crate::test_data::{designs, grid, meta};
use crate::{
    chunk_is_valid, read_chunk, reduce, write_chunk, Layout, TableError, RESPONSES, WORST,
};
use arrow_array::{Array, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn read_all(path: &Path) -> (Vec<RecordBatch>, HashMap<String, String>) {
    let b = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap()).unwrap();
    let kv = b
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .iter()
        .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
        .collect();
    (b.build().unwrap().map(|r| r.unwrap()).collect(), kv)
}

fn u64s(batches: &[RecordBatch], name: &str) -> Vec<u64> {
    batches
        .iter()
        .flat_map(|b| {
            let a = b
                .column_by_name(name)
                .unwrap()
                .as_any()
                .downcast_ref::<UInt64Array>()
                .unwrap();
            a.values().to_vec()
        })
        .collect()
}

fn f64s(batches: &[RecordBatch], name: &str) -> Vec<Option<f64>> {
    batches
        .iter()
        .flat_map(|b| {
            let a = b
                .column_by_name(name)
                .unwrap()
                .as_any()
                .downcast_ref::<Float64Array>()
                .unwrap();
            (0..a.len())
                .map(|i| (!a.is_null(i)).then(|| a.value(i)))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Writes designs of `grid(fp_position)` into chunks of `sizes` designs; returns the paths.
fn write_chunks(dir: &Path, fp_position: usize, sizes: &[u64]) -> (Layout, Vec<PathBuf>) {
    let g = grid(fp_position);
    let layout = Layout::new(&g);
    std::fs::create_dir_all(dir.join("chunks")).unwrap();
    let mut start = 0;
    let mut paths = Vec::new();
    for (i, n) in sizes.iter().enumerate() {
        let path = dir.join("chunks").join(format!("chunk-{i:06}.parquet"));
        let mut m = meta();
        m.extra.push(("chunk_index".into(), i.to_string()));
        write_chunk(&path, &layout, &designs(&g, start..start + n), &m).unwrap();
        paths.push(path);
        start += n;
    }
    (layout, paths)
}

#[test]
fn chunk_round_trip_keeps_nan_none_and_signs() {
    let dir = tempfile::tempdir().unwrap();
    let g = grid(3);
    let layout = Layout::new(&g);
    let ds = designs(&g, 2..9);
    let path = dir.path().join("c.parquet");
    write_chunk(&path, &layout, &ds, &meta()).unwrap();
    assert!(chunk_is_valid(&path, &layout));
    let back = read_chunk(&path, &layout).unwrap();
    // Debug formatting compares NaN equal to NaN and keeps -0.0 distinct from 0.0.
    assert_eq!(format!("{back:?}"), format!("{ds:?}"));
    assert!(back[3]
        .runs
        .iter()
        .all(|r| r.result.responses.max_defl_m.is_nan())); // design 5
    assert_eq!(back[0].runs[0].result.error, None);
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers, [std::ffi::OsString::from("c.parquet")]);
    let (_, kv) = read_all(&path);
    for k in [
        "job_text",
        "job_hash",
        "engine_version",
        "git_commit",
        "schema_version",
        "model_defaults",
    ] {
        assert!(kv.contains_key(k), "{k}");
    }
    assert_eq!(kv["row_count"], "28");
    assert_eq!(kv["first_design_id"], "2");
    assert_eq!(kv["last_design_id"], "8");
}

#[test]
fn runs_are_sorted_within_a_chunk_even_if_given_unsorted() {
    let dir = tempfile::tempdir().unwrap();
    let g = grid(0);
    let layout = Layout::new(&g);
    let mut ds = designs(&g, 0..2);
    ds[0].runs.reverse();
    let path = dir.path().join("c.parquet");
    write_chunk(&path, &layout, &ds, &meta()).unwrap();
    let back = read_chunk(&path, &layout).unwrap();
    assert!(back[0].runs.windows(2).all(|w| w[0].run_id < w[1].run_id));
}

#[test]
fn truncated_or_garbage_chunks_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let g = grid(3);
    let layout = Layout::new(&g);
    let path = dir.path().join("c.parquet");
    let ds = designs(&g, 0..6);
    write_chunk(&path, &layout, &ds, &meta()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let bad = dir.path().join("bad.parquet");
    let n = bytes.len();
    for cut in [0, 1, 4, 8, n / 4, n / 2, n - 9, n - 8, n - 4, n - 1] {
        std::fs::write(&bad, &bytes[..cut]).unwrap();
        assert!(!chunk_is_valid(&bad, &layout), "cut at {cut}");
        assert!(read_chunk(&bad, &layout).is_err(), "cut at {cut}");
    }
    let garbage: Vec<u8> = (0..n).map(|i| (i * 7919 % 251) as u8).collect();
    std::fs::write(&bad, &garbage).unwrap();
    assert!(!chunk_is_valid(&bad, &layout));
    assert!(read_chunk(&bad, &layout).is_err());
    // PAR1 magic at both ends but garbage inside.
    let mut fake = garbage.clone();
    fake[..4].copy_from_slice(b"PAR1");
    fake[n - 4..].copy_from_slice(b"PAR1");
    std::fs::write(&bad, &fake).unwrap();
    assert!(!chunk_is_valid(&bad, &layout));
    // A flipped byte in the data either fails full validation or changes nothing.
    for pos in (4..n / 2).step_by(97) {
        let mut b = bytes.clone();
        b[pos] ^= 0x5a;
        std::fs::write(&bad, &b).unwrap();
        if let Ok(back) = read_chunk(&bad, &layout) {
            assert_eq!(format!("{back:?}"), format!("{ds:?}"), "flip at {pos}");
        }
    }
    assert!(!chunk_is_valid(
        &dir.path().join("missing.parquet"),
        &layout
    ));
}

#[test]
fn a_chunk_of_another_grid_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let (_, paths) = write_chunks(dir.path(), 3, &[4]);
    let mut other = grid(3);
    other.axes[0].values[0] = qzs_job::AxisValue::Number(31.0);
    let other = Layout::new(&other);
    // Same columns, but design 0 has another theta0 in that grid.
    assert!(matches!(
        read_chunk(&paths[0], &other),
        Err(TableError::BadValue { .. })
    ));
    let mut g = grid(3);
    g.axes[2].key = "pedestrian.harmonics_x".into();
    assert!(!chunk_is_valid(&paths[0], &Layout::new(&g)));
}

#[test]
fn write_chunk_rejects_bad_designs() {
    let dir = tempfile::tempdir().unwrap();
    let g = grid(3);
    let layout = Layout::new(&g);
    let path = dir.path().join("c.parquet");
    let mut ds = designs(&g, 0..3);
    ds.swap(0, 1);
    assert!(matches!(
        write_chunk(&path, &layout, &ds, &meta()),
        Err(TableError::OutOfOrder { .. })
    ));
    let mut ds = designs(&g, 0..1);
    ds[0].axis_values[0] = qzs_job::AxisValue::Number(31.0);
    assert!(matches!(
        write_chunk(&path, &layout, &ds, &meta()),
        Err(TableError::BadValue { .. })
    ));
    let mut ds = designs(&g, 0..1);
    ds[0].runs.clear();
    assert!(matches!(
        write_chunk(&path, &layout, &ds, &meta()),
        Err(TableError::EmptyDesign { .. })
    ));
    assert!(!path.exists() && !crate::atomic::temp_path(&path).exists());
}

/// Reduces and checks everything that does not depend on the f_p position.
fn check_reduce(fp_position: usize) {
    let dir = tempfile::tempdir().unwrap();
    let (layout, paths) = write_chunks(dir.path(), fp_position, &[5, 1, 4, 2]);
    let s = reduce(&paths, dir.path(), &layout, &meta()).unwrap();
    assert_eq!((s.chunks, s.designs, s.runs), (4, 12, 48));
    let (runs, kv) = read_all(&s.runs_path);
    let (des, dkv) = read_all(&s.designs_path);
    for kv in [&kv, &dkv] {
        for k in [
            "job_text",
            "job_hash",
            "engine_version",
            "git_commit",
            "schema_version",
            "model_defaults",
        ] {
            assert!(kv.contains_key(k), "{k}");
        }
        assert_eq!(kv["schema_version"], crate::SCHEMA_VERSION.to_string());
        assert_eq!(kv["job_hash"], "0123abcd");
    }
    assert_eq!(kv["row_count"], "48");
    assert_eq!(dkv["row_count"], "12");
    let run_ids = u64s(&runs, "run_id");
    assert_eq!(run_ids, (0..48).collect::<Vec<_>>());
    let design_of = u64s(&runs, "design_id");
    let fp = f64s(&runs, "fp_hz");
    for (i, &r) in run_ids.iter().enumerate() {
        let (d, f) = layout.split_run_id(r).unwrap();
        assert_eq!(design_of[i], d);
        assert_eq!(fp[i], Some([1.5, 2.0, 2.5, 3.0][f as usize]));
    }
    // Values match the input designs.
    let g = grid(fp_position);
    let all = designs(&g, 0..12);
    let by_run: HashMap<u64, &crate::RunOutput> = all
        .iter()
        .flat_map(|d| d.runs.iter())
        .map(|r| (r.run_id, r))
        .collect();
    let defl = f64s(&runs, "max_defl_m");
    let speed = f64s(&runs, "speed_m_per_s");
    for (i, r) in run_ids.iter().enumerate() {
        let x = by_run[r].result.responses.max_defl_m;
        assert_eq!(defl[i], (!x.is_nan()).then_some(x));
        assert_eq!(speed[i], Some(by_run[r].result.speed_m_per_s));
    }
    let beta = f64s(&runs, "beta_s");
    assert!(beta.iter().all(|b| *b == Some(0.8) || *b == Some(1.0)));
    assert!(f64s(&runs, "beta_s_right").iter().all(Option::is_none));
    let mode: Vec<String> = runs
        .iter()
        .flat_map(|b| {
            let a = b
                .column_by_name("load_model")
                .unwrap()
                .as_any()
                .downcast_ref::<StringArray>()
                .unwrap();
            (0..a.len())
                .map(|i| a.value(i).to_string())
                .collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(mode.len(), 48);
    // Designs: sorted ids, worst = max over that design's runs, ties at lowest f_p.
    assert_eq!(u64s(&des, "design_id"), (0..12).collect::<Vec<_>>());
    for (resp, stem) in WORST {
        let worst = f64s(&des, &format!("worst_{resp}"));
        let at = f64s(&des, &format!("fp_at_worst_{stem}_hz"));
        let vals = f64s(&runs, resp);
        for d in 0..12u64 {
            let mut best: Option<(f64, f64)> = None;
            for i in 0..48 {
                if design_of[i] != d {
                    continue;
                }
                if let Some(x) = vals[i] {
                    let f = fp[i].unwrap();
                    if best.is_none_or(|(bx, bf)| x > bx || (x == bx && f < bf)) {
                        best = Some((x, f));
                    }
                }
            }
            assert_eq!(worst[d as usize], best.map(|b| b.0), "{resp} design {d}");
            assert_eq!(at[d as usize], best.map(|b| b.1), "{resp} design {d}");
        }
    }
    let w = f64s(&des, "worst_max_defl_m");
    let at = f64s(&des, "fp_at_worst_max_defl_hz");
    assert_eq!(
        (w[3], at[3]),
        (Some(9e-3), Some(2.5)),
        "tie goes to the lowest f_p"
    );
    assert_eq!(w[5], None, "an unstable design has no worst case");
    assert_eq!(
        (w[7], at[7]),
        (Some(0.5), Some(3.0)),
        "a stroke_exceeded run counts"
    );
    let counts = |name: &str| -> Vec<u32> {
        des.iter()
            .flat_map(|b| {
                b.column_by_name(name)
                    .unwrap()
                    .as_any()
                    .downcast_ref::<UInt32Array>()
                    .unwrap()
                    .values()
                    .to_vec()
            })
            .collect()
    };
    assert_eq!(counts("runs_total"), vec![4; 12]);
    assert_eq!(counts("runs_unstable")[5], 4);
    assert_eq!(counts("runs_stroke_exceeded")[7], 1);
    assert_eq!(counts("runs_ok")[7], 3);
    assert_eq!(f64s(&des, "f3_hz")[0], Some(4.98));
    assert_eq!(f64s(&des, "f4_hz")[0], None);
    // Determinism: a second reduce gives the same bytes; no temporary files are left.
    let first = (
        std::fs::read(&s.runs_path).unwrap(),
        std::fs::read(&s.designs_path).unwrap(),
    );
    reduce(&paths, dir.path(), &layout, &meta()).unwrap();
    let second = (
        std::fs::read(&s.runs_path).unwrap(),
        std::fs::read(&s.designs_path).unwrap(),
    );
    assert!(first == second, "reduce is not deterministic");
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["chunks", "designs.parquet", "runs.parquet"]);
}

#[test]
fn reduce_fp_last_streams_in_order() {
    check_reduce(3);
}

#[test]
fn reduce_fp_first_merges_run_ids() {
    check_reduce(0);
}

#[test]
fn reduce_fp_in_the_middle_merges_run_ids() {
    check_reduce(1);
    check_reduce(2);
}

#[test]
fn reduce_partial_set_of_chunks_and_corrupt_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let (layout, paths) = write_chunks(dir.path(), 1, &[3, 3, 3, 3]);
    let s = reduce(
        &[paths[0].clone(), paths[2].clone()],
        dir.path(),
        &layout,
        &meta(),
    )
    .unwrap();
    assert_eq!((s.designs, s.runs), (6, 24));
    let (runs, _) = read_all(&s.runs_path);
    let ids = u64s(&runs, "run_id");
    assert!(ids.windows(2).all(|w| w[0] < w[1]));
    // Out of chunk order is refused.
    let err = reduce(
        &[paths[2].clone(), paths[0].clone()],
        dir.path(),
        &layout,
        &meta(),
    )
    .unwrap_err();
    assert!(matches!(err, TableError::OutOfOrder { .. }), "{err}");
    // A corrupt chunk aborts and leaves the previous outputs untouched.
    let before = std::fs::read(&s.runs_path).unwrap();
    let bytes = std::fs::read(&paths[3]).unwrap();
    std::fs::write(&paths[3], &bytes[..bytes.len() / 2]).unwrap();
    assert!(reduce(&paths, dir.path(), &layout, &meta()).is_err());
    assert_eq!(std::fs::read(&s.runs_path).unwrap(), before);
    assert!(!crate::atomic::temp_path(&s.runs_path).exists());
    assert!(!dir.path().join(".reduce-spill.tmp").exists());
}

#[test]
fn schemas_document_every_response() {
    let layout = Layout::new(&grid(3));
    let runs = layout.runs_schema();
    for r in RESPONSES {
        assert!(runs.field_with_name(r).is_ok(), "{r}");
    }
    let designs = layout.designs_schema();
    for (r, stem) in WORST {
        assert!(designs.field_with_name(&format!("worst_{r}")).is_ok());
        assert!(designs
            .field_with_name(&format!("fp_at_worst_{stem}_hz"))
            .is_ok());
    }
}

/// docs/output-schema.md names every column of the chunk, runs and designs tables (or the
/// pattern that stands for it: the axis columns, `worst_<response>`, `fp_at_worst_<stem>_hz`,
/// `f1_hz` … `f4_hz`, a chunk's `static_<end>_<name>` as `_<name>`), and its version is
/// [`crate::SCHEMA_VERSION`]: a column added without its row fails here.
#[test]
fn the_schema_page_names_every_column() {
    let page = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/output-schema.md"),
    )
    .unwrap();
    let named = |n: &str| page.contains(&format!("`{n}`"));
    let version = crate::SCHEMA_VERSION;
    assert!(
        page.starts_with(&format!("# Output schema (schema version {version})")),
        "the page's title names schema version {version}"
    );
    assert!(page.contains(&format!("now **{version}**")));
    assert!(page.contains(&format!("| `schema_version` | `{version}` |")));
    let layout = Layout::new(&grid(2));
    let axes: Vec<String> = layout
        .axis_columns()
        .iter()
        .map(|(_, c)| c.to_string())
        .collect();
    let mut missing = Vec::new();
    for schema in [
        layout.chunk_schema(),
        layout.runs_schema(),
        layout.designs_schema(),
    ] {
        for f in schema.fields() {
            let n = f.name().as_str();
            let covered = named(n)
                || (axes.iter().any(|a| a == n) && n != "fp_hz")
                || n.strip_prefix("worst_").is_some_and(&named)
                || (n.starts_with("fp_at_worst_") && n.ends_with("_hz"))
                || (["f2_hz", "f3_hz"].contains(&n) && page.contains("`f1_hz` … `f4_hz`"))
                || ["static_left_", "static_right_"].iter().any(|p| {
                    n.strip_prefix(p).is_some_and(|rest| {
                        named(&format!("_{rest}")) || named(&format!("static_<end>_{rest}"))
                    })
                });
            if !covered {
                missing.push(n.to_string());
            }
        }
    }
    assert!(
        missing.is_empty(),
        "not in docs/output-schema.md: {missing:?}"
    );
}

#[test]
fn a_designs_table_without_rows_gets_its_pareto_column() {
    // A partial reduce before any chunk was committed: no rows, every column.
    let dir = tempfile::tempdir().unwrap();
    let (layout, _) = write_chunks(dir.path(), 1, &[3]);
    let s = reduce(&[], dir.path(), &layout, &meta()).unwrap();
    assert_eq!(s.designs, 0);
    let objectives = vec![
        "worst_max_defl_m".to_string(),
        "worst_max_acc_m_s2".to_string(),
    ];
    assert_eq!(crate::mark_pareto(&s.designs_path, &objectives).unwrap(), 0);
    let b = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&s.designs_path).unwrap())
        .unwrap();
    assert!(b.schema().field_with_name("pareto").is_ok());
}

/// With the crowd objective, a design whose crowd check stopped (its peak only a value up
/// to the stop) is never flagged, even where its numbers would dominate; without the crowd
/// objective the crowd status plays no part.
#[test]
fn a_stopped_crowd_check_keeps_a_design_off_the_front() {
    use arrow_array::{ArrayRef, BooleanArray};
    use std::sync::Arc;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("designs.parquet");
    let text = |v: &[&str]| Arc::new(StringArray::from(v.to_vec())) as ArrayRef;
    let num = |v: &[f64]| Arc::new(Float64Array::from(v.to_vec())) as ArrayRef;
    let yes = || Arc::new(BooleanArray::from(vec![true; 3])) as ArrayRef;
    crate::write_columns(
        &path,
        vec![
            ("design_status".into(), text(&["ok", "ok", "ok"]), false),
            ("admissible".into(), yes(), false),
            ("all_ok".into(), yes(), false),
            (
                "crowd_design_status".into(),
                text(&["stroke_exceeded", "stiffened", "ok"]),
                false,
            ),
            // Design 0 would dominate both others on (deflection, crowd peak).
            ("worst_max_defl_m".into(), num(&[0.01, 0.02, 0.03]), true),
            ("crowd_max_acc_m_s2".into(), num(&[0.1, 0.5, 0.4]), true),
        ],
        &[],
    )
    .unwrap();
    let flags = |objectives: &[&str]| {
        let o: Vec<String> = objectives.iter().map(|s| s.to_string()).collect();
        crate::mark_pareto(&path, &o).unwrap();
        crate::read_frame(&path).unwrap().bool("pareto").unwrap()
    };
    assert_eq!(
        flags(&["worst_max_defl_m", "crowd_max_acc_m_s2"]),
        [Some(false), Some(true), Some(true)]
    );
    assert_eq!(
        flags(&["worst_max_defl_m"]),
        [Some(true), Some(false), Some(false)]
    );
}

/// A comfort class needs a run integrated to the end: design 9 with every run diverged
/// (its partial peaks kept, as the worst case keeps them) gets none, design 8 beside it
/// with one run at its stroke limit keeps its class, and design 5 (unstable, no run) none.
#[test]
fn a_design_whose_runs_all_stopped_has_no_comfort_class() {
    let dir = tempfile::tempdir().unwrap();
    let g = grid(3);
    let layout = Layout::new(&g);
    let mut ds = designs(&g, 4..10);
    for r in &mut ds[5].runs {
        r.result.status = qzs_solver::Status::Diverged;
    }
    ds[4].runs[0].result.status = qzs_solver::Status::StrokeExceeded;
    let path = dir.path().join("chunk-000000.parquet");
    write_chunk(&path, &layout, &ds, &meta()).unwrap();
    let s = reduce(&[path], dir.path(), &layout, &meta()).unwrap();
    let (des, _) = read_all(&s.designs_path);
    let class: Vec<Option<String>> = des
        .iter()
        .flat_map(|b| {
            let a = b
                .column_by_name("comfort_class")
                .unwrap()
                .as_any()
                .downcast_ref::<StringArray>()
                .unwrap();
            (0..a.len())
                .map(|i| (!a.is_null(i)).then(|| a.value(i).to_string()))
                .collect::<Vec<_>>()
        })
        .collect();
    let worst = f64s(&des, "worst_max_acc_m_s2");
    assert_eq!(u64s(&des, "design_id"), (4..10).collect::<Vec<_>>());
    assert!(
        worst[5].is_some(),
        "the partial peaks stay in the worst case"
    );
    assert_eq!(class[5], None, "design 9, every run diverged: {class:?}");
    assert_eq!(class[1], None, "design 5, unstable: {class:?}");
    for i in [0, 2, 3, 4] {
        assert!(class[i].is_some(), "design {}: {class:?}", i + 4);
    }
}
