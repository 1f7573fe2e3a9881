//! Renders every kind of figure from small in-memory (and Parquet) data and
//! checks the files: valid SVG/PNG of the requested size, with the expected
//! number of curves or cells.

use arrow_array::types::Int32Type;
use arrow_array::{ArrayRef, BooleanArray, DictionaryArray, Float64Array, UInt64Array};
use qzs_plot::frequencies::{self, Sweep};
use qzs_plot::heatmap::{self, HeatRequest, COLORBAR_STEPS, OTHER_RECTS};
use qzs_plot::history::{self, Rms};
use qzs_plot::response::{self, ResponseRequest};
use qzs_plot::{save, Column, Figure, PlotError, Size, Table};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Where the figures go: a temporary folder, or `$QZS_PLOT_KEEP` to look at them.
fn out_dir() -> (Option<tempfile::TempDir>, PathBuf) {
    match std::env::var_os("QZS_PLOT_KEEP") {
        Some(d) => {
            std::fs::create_dir_all(&d).unwrap();
            (None, PathBuf::from(d))
        }
        None => {
            let t = tempfile::tempdir().unwrap();
            let p = t.path().to_path_buf();
            (Some(t), p)
        }
    }
}

/// Parses an SVG as XML and returns (width, height, count of each element name).
fn svg_elements(path: &Path) -> (u32, u32, std::collections::BTreeMap<String, usize>) {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("SVG is well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    let w = root.attribute("width").unwrap().parse().unwrap();
    let h = root.attribute("height").unwrap().parse().unwrap();
    let mut counts = std::collections::BTreeMap::new();
    for n in doc.descendants().filter(|n| n.is_element()) {
        *counts.entry(n.tag_name().name().to_string()).or_insert(0) += 1;
    }
    (w, h, counts)
}

/// Decodes a PNG: (width, height, RGB pixels).
fn png_pixels(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    let step = info.color_type.samples();
    assert!(step >= 3, "colour PNG");
    let px = buf[..info.buffer_size()]
        .chunks(step)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width, info.height, px)
}

/// Polylines drawn in a colour other than black (the axes and ticks are
/// black): the curves and their legend samples.
fn coloured_polylines(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke") != Some("#000000"))
        .count()
}

fn count_color(px: &[[u8; 3]], c: plotters::style::RGBColor) -> usize {
    px.iter().filter(|p| **p == [c.0, c.1, c.2]).count()
}

fn n(v: &[f64]) -> Column {
    Column::Number(v.to_vec())
}

/// A runs table: designs 0..3 (θ0 = 30, 40, 50°), f_p 1.5..3.0 step 0.3.
fn runs_table() -> Table {
    let mut id = vec![];
    let mut th = vec![];
    let mut fp = vec![];
    let mut defl = vec![];
    let mut status = vec![];
    for d in 0..3 {
        for k in 0..6 {
            id.push(d as f64);
            th.push(30.0 + 10.0 * d as f64);
            let f = 1.5 + 0.3 * k as f64;
            fp.push(f);
            defl.push(1e-3 * (1.0 + d as f64) * (1.0 + (f - 2.0).powi(2)));
            status.push(Some("ok".to_string()));
        }
    }
    Table::from_columns(
        Path::new("runs.parquet"),
        vec![
            ("design_id", n(&id)),
            ("theta0_deg", n(&th)),
            ("fp_hz", n(&fp)),
            ("max_defl_m", n(&defl)),
            ("status", Column::Text(status)),
        ],
    )
}

fn request(designs: Vec<u64>) -> ResponseRequest {
    ResponseRequest {
        designs,
        labels: vec![],
        response: "max_defl_m".into(),
        percent_vs: None,
        title: None,
    }
}

#[test]
fn response_svg_has_one_line_per_design_and_legend() {
    let (_keep, dir) = out_dir();
    let chart = response::chart(&runs_table(), &request(vec![0, 1, 2])).unwrap();
    assert_eq!(chart.y_label, "max. mid-span deflection (mm)");
    assert_eq!(chart.series[0].label, "design 0: θ0=30°");
    // In mm.
    assert!((chart.series[1].points[0].1 - 2.0 * 1.25).abs() < 1e-12);
    let path = dir.join("response.svg");
    save(
        &chart,
        &path,
        Size {
            width_px: 800,
            height_px: 500,
        },
    )
    .unwrap();
    let (w, h, counts) = svg_elements(&path);
    assert_eq!((w, h), (800, 500));
    // Three curves, each with its legend sample.
    assert_eq!(coloured_polylines(&path), 6);
    assert!(counts["text"] > 10);
    let text = std::fs::read_to_string(&path).unwrap();
    for label in [
        "design 0: θ0=30°",
        "design 2: θ0=50°",
        "pacing frequency f_p (Hz)",
    ] {
        assert!(text.contains(label), "{label}");
    }
}

#[test]
fn response_png_has_the_size_and_one_colour_per_curve() {
    let (_keep, dir) = out_dir();
    let chart = response::chart(&runs_table(), &request(vec![0, 2])).unwrap();
    let path = dir.join("response.png");
    save(
        &chart,
        &path,
        Size {
            width_px: 640,
            height_px: 400,
        },
    )
    .unwrap();
    let (w, h, px) = png_pixels(&path);
    assert_eq!((w, h), (640, 400));
    let p = qzs_plot::figure::PALETTE;
    assert!(count_color(&px, p[0]) > 200, "first curve drawn");
    assert!(count_color(&px, p[1]) > 200, "second curve drawn");
    assert_eq!(count_color(&px, p[2]), 0, "no third curve");
}

#[test]
fn response_percent_against_a_reference() {
    let mut req = request(vec![0, 1]);
    req.percent_vs = Some(0);
    let chart = response::chart(&runs_table(), &req).unwrap();
    assert!(chart.series[0].points.iter().all(|p| p.1 == 0.0));
    assert!(chart.series[1]
        .points
        .iter()
        .all(|p| (p.1 - 100.0).abs() < 1e-9));
    assert!(chart.y_label.contains("(%)"));
}

#[test]
fn response_where_selects_by_axis_value() {
    let runs = runs_table();
    assert_eq!(
        response::select_where(&runs, &[("theta0_deg".into(), 40.0)]).unwrap(),
        vec![1]
    );
    assert!(response::select_where(&runs, &[("beta_s".into(), 1.0)]).is_err());
}

#[test]
fn response_bad_input_is_named() {
    let runs = runs_table();
    let e = response::chart(&runs, &request(vec![7])).unwrap_err();
    assert!(
        matches!(e, PlotError::UnknownDesign { design_id: 7, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("0..2"), "{e}");
    let mut r = request(vec![0]);
    r.response = "max_nope_m".into();
    let e = response::chart(&runs, &r).unwrap_err();
    assert!(
        matches!(e, PlotError::MissingColumn { .. }) && e.is_bad_input(),
        "{e}"
    );
    let chart = response::chart(&runs, &request(vec![0])).unwrap();
    let e = save(&chart, Path::new("x.jpg"), Size::default()).unwrap_err();
    assert!(matches!(e, PlotError::UnknownExtension { .. }), "{e}");
}

#[test]
fn a_failed_run_is_a_gap() {
    let mut runs = runs_table();
    let i = runs.names.iter().position(|n| n == "status").unwrap();
    if let Column::Text(s) = &mut runs.columns[i] {
        s[2] = Some("diverged".into());
    }
    let chart = response::chart(&runs, &request(vec![0])).unwrap();
    assert_eq!(chart.line_count(), 2);
    let (_keep, dir) = out_dir();
    let path = dir.join("gap.svg");
    save(&chart, &path, Size::default()).unwrap();
    // Two segments and one legend sample.
    assert_eq!(coloured_polylines(&path), 3);
}

#[test]
fn frequencies_chart_has_one_curve_per_mode_and_the_qzs_marker() {
    let mut model = qzs_solver::Model::default();
    model.left.theta0_rad = 30f64.to_radians();
    model.right.theta0_rad = 30f64.to_radians();
    let values: Vec<f64> = (0..30).map(|i| 1e5 + 5e4 * i as f64).collect();
    // Synthetic frequencies shaped like the study's Fig. 6: f1, f2 reach zero at k_h,QZSS.
    let kq = frequencies::k_h_qzss_n_per_m(&model);
    let freqs: Vec<Vec<f64>> = values
        .iter()
        .map(|&k| {
            if k > kq {
                vec![]
            } else {
                vec![
                    0.9 * (1.0 - k / kq).sqrt(),
                    1.7 * (1.0 - k / kq).sqrt(),
                    5.0,
                    12.7,
                ]
            }
        })
        .collect();
    let chart = frequencies::chart_from(&model, Sweep::KhNPerM, &values, &freqs, None).unwrap();
    assert_eq!(chart.series.len(), 4);
    assert_eq!(chart.markers.len(), 1);
    assert!(chart.x_label.contains("(kN/m)"));
    let (_keep, dir) = out_dir();
    let path = dir.join("frequencies.svg");
    save(&chart, &path, Size::default()).unwrap();
    let (w, h, _) = svg_elements(&path);
    assert_eq!((w, h), (1000, 600));
    // Four modes and the k_h,QZSS line, each with a legend sample.
    assert_eq!(coloured_polylines(&path), 10);
    let png = dir.join("frequencies.png");
    save(
        &chart,
        &png,
        Size {
            width_px: 900,
            height_px: 700,
        },
    )
    .unwrap();
    let (w, h, px) = png_pixels(&png);
    assert_eq!((w, h), (900, 700));
    for c in &qzs_plot::figure::PALETTE[..4] {
        assert!(count_color(&px, *c) > 100);
    }
}

fn history_table() -> Table {
    let t: Vec<f64> = (0..500).map(|i| i as f64 * 0.02).collect();
    let w: Vec<f64> = t
        .iter()
        .map(|t| 1e-3 * (2.0 * t).sin() * (t / 3.0).min(1.0))
        .collect();
    let a: Vec<f64> = t.iter().map(|t| -4.0e-3 * (2.0 * t).sin()).collect();
    Table::from_columns(
        Path::new("th.parquet"),
        vec![("t_s", n(&t)), ("w_mid_m", n(&w)), ("acc_mid_m_s2", n(&a))],
    )
}

#[test]
fn history_has_two_panels_with_signal_and_rms() {
    let panels = history::panels(&history_table(), Rms::Cumulative, None).unwrap();
    assert_eq!(panels.panels.len(), 2);
    assert_eq!(panels.panels[0].y_label, "w(L/2) (mm)");
    let (_keep, dir) = out_dir();
    let path = dir.join("history.svg");
    save(
        &panels,
        &path,
        Size {
            width_px: 1000,
            height_px: 800,
        },
    )
    .unwrap();
    let (w, h, _) = svg_elements(&path);
    assert_eq!((w, h), (1000, 800));
    // Two panels × (signal + RMS) curves, each with its legend sample.
    assert_eq!(coloured_polylines(&path), 8);
    let png = dir.join("history.png");
    save(
        &panels,
        &png,
        Size {
            width_px: 1000,
            height_px: 800,
        },
    )
    .unwrap();
    assert_eq!(png_pixels(&png).0, 1000);
    let e = history::panels(&history_table(), Rms::Window(-1.0), None).unwrap_err();
    assert!(e.is_bad_input());
}

/// Designs on θ0 × β_s (4 × 3), λ two values: one unstable, one without
/// equilibrium, β_s = 1.1 inadmissible.
fn designs_table() -> Table {
    let (mut id, mut th, mut bs, mut lam, mut v, mut eq, mut st, mut adm) = (
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
    );
    let mut k = 0.0;
    for l in [0.0, 20000.0] {
        for b in [0.8, 0.9, 1.1] {
            for t in [20.0, 30.0, 40.0, 50.0] {
                id.push(k);
                k += 1.0;
                th.push(t);
                bs.push(b);
                lam.push(l);
                let unstable = b > 1.0 && t == 50.0;
                let noeq = b > 1.0 && t == 20.0;
                v.push(if unstable || noeq {
                    f64::NAN
                } else {
                    1e-3 * (t / 10.0) * b * (1.0 + l / 1e4)
                });
                eq.push(Some(!noeq));
                st.push(Some(!unstable && !noeq));
                adm.push(Some(b <= 1.0));
            }
        }
    }
    Table::from_columns(
        Path::new("designs.parquet"),
        vec![
            ("design_id", n(&id)),
            ("theta0_deg", n(&th)),
            ("beta_s", n(&bs)),
            ("lambda_n_s_per_m", n(&lam)),
            ("equilibrium_found", Column::Bool(eq)),
            ("stable", Column::Bool(st)),
            ("admissible", Column::Bool(adm)),
            ("worst_max_defl_m", n(&v)),
        ],
    )
}

fn heat_request(fix: Vec<(String, f64)>) -> HeatRequest {
    HeatRequest {
        x: "theta0_deg".into(),
        y: "beta_s".into(),
        value: "worst_max_defl_m".into(),
        fix,
        title: None,
    }
}

#[test]
fn heatmap_svg_has_one_rect_per_cell_and_marks() {
    let (map, auto) = heatmap::build(
        &designs_table(),
        &heat_request(vec![("lambda_n_s_per_m".into(), 20000.0)]),
    )
    .unwrap();
    assert!(auto.is_empty());
    assert_eq!((map.xs.len(), map.ys.len()), (4, 3));
    assert!(map.title.contains("λ = 20 kN·s/m"), "{}", map.title);
    let (_keep, dir) = out_dir();
    let path = dir.join("heatmap.svg");
    save(&map, &path, Size::default()).unwrap();
    let (w, h, counts) = svg_elements(&path);
    assert_eq!((w, h), (1000, 600));
    assert_eq!(counts["rect"], 12 + COLORBAR_STEPS + OTHER_RECTS);
    // Dots: one unstable and one no-equilibrium cell plus the two legend swatches, and
    // the ring of the legend's "a run stopped" (no design here has a stopped run).
    assert_eq!(counts["circle"], 5);
    // White crosses (two lines each): four inadmissible cells plus the legend swatch.
    assert_eq!(count_white_lines(&path), 2 * 5);
    let png = dir.join("heatmap.png");
    save(
        &map,
        &png,
        Size {
            width_px: 700,
            height_px: 500,
        },
    )
    .unwrap();
    let (w, h, px) = png_pixels(&png);
    assert_eq!((w, h), (700, 500));
    assert!(count_color(&px, heatmap::UNSTABLE_GREY) > 500);
    assert!(count_color(&px, heatmap::NO_EQUILIBRIUM_GREY) > 500);
}

/// White lines: the crosses of inadmissible designs (each on a black halo).
fn count_white_lines(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("line") && n.attribute("stroke") == Some("#FFFFFF"))
        .count()
}

#[test]
fn heatmap_cells_scale_with_the_grid() {
    let (_keep, dir) = out_dir();
    let mut small = designs_table();
    // Keep β_s ≤ 0.9 only: a 4 × 2 grid.
    let b = small.numbers("beta_s").unwrap().to_vec();
    let keep: Vec<usize> = (0..small.rows).filter(|&r| b[r] < 1.0).collect();
    for c in small.columns.iter_mut() {
        *c = match c {
            Column::Number(v) => Column::Number(keep.iter().map(|&r| v[r]).collect()),
            Column::Bool(v) => Column::Bool(keep.iter().map(|&r| v[r]).collect()),
            Column::Text(v) => Column::Text(keep.iter().map(|&r| v[r].clone()).collect()),
        };
    }
    small.rows = keep.len();
    let (map, auto) = heatmap::build(&small, &heat_request(vec![])).unwrap();
    // λ left open: the value nearest the middle (0 and 20000: the lower, 0) is chosen.
    assert_eq!(auto, vec![("lambda_n_s_per_m".to_string(), 0.0)]);
    let path = dir.join("heatmap-small.svg");
    save(&map, &path, Size::default()).unwrap();
    assert_eq!(
        svg_elements(&path).2["rect"],
        8 + COLORBAR_STEPS + OTHER_RECTS
    );
}

#[test]
fn heatmap_bad_input() {
    let d = designs_table();
    let e = heatmap::build(&d, &heat_request(vec![("lambda_n_s_per_m".into(), 5.0)])).unwrap_err();
    assert!(e.to_string().contains("values present: 0, 20000"), "{e}");
    let mut r = heat_request(vec![]);
    r.x = "nope_deg".into();
    assert!(matches!(
        heatmap::build(&d, &r).unwrap_err(),
        PlotError::MissingColumn { .. }
    ));
    r.x = "beta_s".into();
    assert!(heatmap::build(&d, &r).is_err());
}

#[test]
fn parquet_files_are_read_with_dictionary_status() {
    let (_keep, dir) = out_dir();
    let path = dir.join("runs.parquet");
    let keys = arrow_array::Int32Array::from(vec![0, 0, 1]);
    let values = arrow_array::StringArray::from(vec!["ok", "unstable"]);
    let status = DictionaryArray::<Int32Type>::try_new(keys, Arc::new(values)).unwrap();
    let columns: Vec<(&str, ArrayRef)> = vec![
        (
            "design_id",
            Arc::new(UInt64Array::from(vec![0u64, 0, 1])) as ArrayRef,
        ),
        (
            "fp_hz",
            Arc::new(Float64Array::from(vec![1.5, 1.8, 1.5])) as ArrayRef,
        ),
        (
            "max_defl_m",
            Arc::new(Float64Array::from(vec![Some(1e-3), Some(2e-3), None])) as ArrayRef,
        ),
        (
            "stable",
            Arc::new(BooleanArray::from(vec![true, true, false])) as ArrayRef,
        ),
        ("status", Arc::new(status) as ArrayRef),
    ];
    let columns = columns
        .into_iter()
        .map(|(n, a)| (n.to_string(), a))
        .collect();
    qzs_table::write_frame(&path, columns, &[]).unwrap();
    let t = Table::read(&path).unwrap();
    assert_eq!(t.rows, 3);
    assert_eq!(t.numbers("design_id").unwrap(), &[0.0, 0.0, 1.0]);
    assert!(t.numbers("max_defl_m").unwrap()[2].is_nan());
    assert_eq!(t.texts("status").unwrap()[2].as_deref(), Some("unstable"));
    assert_eq!(t.bools("stable").unwrap()[2], Some(false));
    assert!(matches!(
        t.texts("fp_hz"),
        Err(PlotError::ColumnType { .. })
    ));
    let e = Table::read(&dir.join("missing.parquet")).unwrap_err();
    assert!(e.is_bad_input());
    std::fs::write(dir.join("junk.parquet"), b"not parquet").unwrap();
    assert!(matches!(
        Table::read(&dir.join("junk.parquet")),
        Err(PlotError::Parquet { .. })
    ));
}

#[test]
fn sizes_are_checked() {
    let chart = response::chart(&runs_table(), &request(vec![0])).unwrap();
    let e = save(
        &chart,
        Path::new("a.svg"),
        Size {
            width_px: 10,
            height_px: 600,
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("--width"), "{e}");
    // The trait is usable directly too.
    fn _is_figure<F: Figure>(_: &F) {}
    _is_figure(&chart);
}

/// A design whose run stopped has only a partial worst case (a lower bound): its cell is
/// not coloured by it, it gets a ring and the legend says so; a static value of the same
/// design is still drawn.
#[test]
fn a_design_with_a_stopped_run_is_not_coloured_by_its_partial_peak() {
    let base = designs_table();
    let rows = base.numbers("design_id").unwrap().len();
    // Design 1 (θ0 = 30°, β_s = 0.8, λ = 0) has a run that stopped.
    let all_ok: Vec<Option<bool>> = (0..rows).map(|i| Some(i != 1)).collect();
    let mut names: Vec<&str> = base.names.iter().map(|s| s.as_str()).collect();
    names.push("all_ok");
    let mut columns: Vec<Column> = base.columns.clone();
    columns.push(Column::Bool(all_ok));
    let t = Table::from_columns(
        Path::new("designs.parquet"),
        names.into_iter().zip(columns).collect(),
    );
    let req = heat_request(vec![("lambda_n_s_per_m".into(), 0.0)]);
    let (map, _) = heatmap::build(&t, &req).unwrap();
    let stopped: Vec<_> = map
        .cells
        .iter()
        .filter(|c| c.state == heatmap::State::RunsStopped)
        .collect();
    assert_eq!(stopped.len(), 1);
    let (_keep, dir) = out_dir();
    let path = dir.join("stopped.svg");
    save(&map, &path, Size::default()).unwrap();
    let (_, _, counts) = svg_elements(&path);
    // The five of the plain map, and the ring of the stopped design.
    assert_eq!(counts["circle"], 6);
    assert!(std::fs::read_to_string(&path)
        .unwrap()
        .contains("a run stopped"));
    // A static column of the same design is its own value.
    let mut r = req.clone();
    r.value = "theta0_deg".into();
    r.x = "beta_s".into();
    r.y = "lambda_n_s_per_m".into();
    r.fix = vec![("theta0_deg".into(), 30.0)];
    let (map, _) = heatmap::build(&t, &r).unwrap();
    assert!(map
        .cells
        .iter()
        .all(|c| c.state != heatmap::State::RunsStopped));
}

/// An axis column without a finite value (β_s or k_h of linear supports) is not the axis a
/// map fixes automatically (it fixed nothing, and panicked finding its middle).
#[test]
fn an_all_nan_axis_column_is_not_fixed() {
    let base = designs_table();
    let rows = base.numbers("design_id").unwrap().len();
    let mut names: Vec<&str> = base.names.iter().map(|s| s.as_str()).collect();
    names.push("k_h_n_per_m");
    let mut columns: Vec<Column> = base.columns.clone();
    columns.push(n(&vec![f64::NAN; rows]));
    let t = Table::from_columns(
        Path::new("designs.parquet"),
        names.into_iter().zip(columns).collect(),
    );
    let (_, auto) = heatmap::build(&t, &heat_request(vec![])).unwrap();
    assert_eq!(auto, vec![("lambda_n_s_per_m".to_string(), 0.0)]);
}
