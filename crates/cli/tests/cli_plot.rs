//! `qzs plot`: every kind rendered from small real outputs of the binary
//! (a `simulate --out`, a tiny sweep), checked as files: valid SVG (XML)
//! or PNG of the requested size with the expected number of curves or
//! cells; bad input exits 2 with a clear message.

use std::path::Path;
use std::process::{Command, Output};

fn qzs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qzs"))
        .args(args)
        .output()
        .expect("qzs runs")
}

fn ok(args: &[&str]) -> Output {
    let out = qzs(args);
    assert!(
        out.status.success(),
        "qzs {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn bad(args: &[&str], needle: &str) {
    let out = qzs(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "qzs {args:?}: {err}");
    assert!(
        err.contains(needle),
        "qzs {args:?}: `{needle}` not in: {err}"
    );
}

struct Svg {
    width: u32,
    height: u32,
    /// Polylines not drawn in black (the axes and ticks are black): curves and legend samples.
    coloured_polylines: usize,
    rects: usize,
    text: String,
}

fn svg(path: &Path) -> Svg {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    let count = |f: &dyn Fn(roxmltree::Node) -> bool| {
        doc.descendants()
            .filter(|n| n.is_element() && f(*n))
            .count()
    };
    Svg {
        width: root.attribute("width").unwrap().parse().unwrap(),
        height: root.attribute("height").unwrap().parse().unwrap(),
        coloured_polylines: count(&|n| {
            n.has_tag_name("polyline") && n.attribute("stroke") != Some("#000000")
        }),
        rects: count(&|n| n.has_tag_name("rect")),
        text: text.clone(),
    }
}

/// (width, height) of a decoded PNG, and how many pixels have each of `colours`.
fn png(path: &Path, colours: &[[u8; 3]]) -> (u32, u32, Vec<usize>) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    let step = info.color_type.samples();
    let px: Vec<&[u8]> = buf[..info.buffer_size()].chunks(step).collect();
    let counts = colours
        .iter()
        .map(|c| px.iter().filter(|p| p[..3] == c[..]).count())
        .collect();
    (info.width, info.height, counts)
}

/// The first five series colours of qzs-plot's palette.
const PALETTE: [[u8; 3]; 5] = [
    [0, 114, 178],
    [213, 94, 0],
    [0, 158, 115],
    [204, 121, 167],
    [230, 159, 0],
];

#[test]
fn help_lists_the_four_kinds() {
    let out = ok(&["plot", "--help"]);
    let text = String::from_utf8_lossy(&out.stdout);
    for kind in ["response", "frequencies", "history", "heatmap"] {
        assert!(text.contains(kind), "{kind} missing from: {text}");
    }
}

#[test]
fn frequencies_from_the_solver() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("f.svg");
    let f_s = f.to_str().unwrap();
    ok(&[
        "plot",
        "frequencies",
        "--set",
        "support.theta0_deg=30",
        "--k-h",
        "200000:1800000:33",
        "--out",
        f_s,
    ]);
    let s = svg(&f);
    assert_eq!((s.width, s.height), (1000, 600));
    // f1..f4 and the k_h,QZSS line, each with its legend sample.
    assert_eq!(s.coloured_polylines, 10);
    assert!(s.text.contains("k_h,QZSS = 1220 kN/m"), "marker label");
    assert!(s.text.contains("(kN/m)") && s.text.contains("(Hz)"));

    let p = dir.path().join("f.png");
    let p_s = p.to_str().unwrap();
    ok(&[
        "plot",
        "frequencies",
        "--set",
        "solver.modes=3",
        "--beta-s",
        "0.2:1.0:21",
        "--width",
        "700",
        "--height",
        "450",
        "--out",
        p_s,
    ]);
    let (w, h, counts) = png(&p, &PALETTE);
    assert_eq!((w, h), (700, 450));
    assert!(
        counts[..3].iter().all(|&c| c > 100),
        "three modes drawn: {counts:?}"
    );
    assert_eq!(counts[3], 0, "no fourth mode: {counts:?}");
}

#[test]
fn history_from_simulate_out() {
    let dir = tempfile::tempdir().unwrap();
    let th = dir.path().join("th.parquet");
    let th_s = th.to_str().unwrap();
    ok(&[
        "simulate",
        "--set",
        "pedestrian.fp_hz=2.5",
        "--set",
        "bridge.length_m=20",
        "--out",
        th_s,
    ]);
    let f = dir.path().join("h.svg");
    let f_s = f.to_str().unwrap();
    ok(&["plot", "history", th_s, "--out", f_s, "--height", "800"]);
    let s = svg(&f);
    assert_eq!((s.width, s.height), (1000, 800));
    // Two panels, each the signal and its running RMS with legend samples (8 lines), and
    // the walker's transfer marked in each: on the deck, stepping off, off the deck, each
    // a line with its legend sample (12).
    assert_eq!(s.coloured_polylines, 8 + 12);
    // A sudden arrival (transfer_s = 0) has no transfer to mark.
    let th0 = dir.path().join("th0.parquet");
    let f0 = dir.path().join("h0.svg");
    ok(&[
        "simulate",
        "--set",
        "pedestrian.fp_hz=2.5",
        "--set",
        "bridge.length_m=20",
        "--set",
        "pedestrian.transfer_s=0",
        "--out",
        th0.to_str().unwrap(),
    ]);
    ok(&[
        "plot",
        "history",
        th0.to_str().unwrap(),
        "--out",
        f0.to_str().unwrap(),
        "--height",
        "800",
    ]);
    assert_eq!(svg(&f0).coloured_polylines, 8);
    assert!(
        s.text.contains("w(L/2) (mm)")
            && s.text.contains("acceleration (m/s²)")
            && s.text.contains("time t (s)")
    );
    assert!(s.text.contains("running RMS over [0, t]"));
    let p = dir.path().join("h.png");
    let p_s = p.to_str().unwrap();
    ok(&[
        "plot", "history", th_s, "--window", "1.5", "--out", p_s, "--width", "640", "--height",
        "640",
    ]);
    assert_eq!(png(&p, &[]).0, 640);
    bad(
        &["plot", "history", th_s, "--window", "0", "--out", p_s],
        "--window",
    );
}

#[test]
fn bad_input_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let th = dir.path().join("th.parquet");
    let th_s = th.to_str().unwrap();
    ok(&["simulate", "--set", "bridge.length_m=20", "--out", th_s]);
    bad(&["plot", "history", th_s, "--out", "x.jpg"], ".svg or .png");
    bad(
        &[
            "plot",
            "history",
            "/nonexistent/th.parquet",
            "--out",
            "x.svg",
        ],
        "/nonexistent/th.parquet",
    );
    bad(
        &["plot", "history", th_s, "--out", "x.svg", "--width", "5"],
        "--width",
    );
    // A time history has no runs columns.
    bad(
        &["plot", "response", th_s, "--design", "0", "--out", "x.svg"],
        "no column `design_id`",
    );
    bad(
        &[
            "plot",
            "heatmap",
            th_s,
            "--x",
            "theta0_deg",
            "--y",
            "beta_s",
            "--out",
            "x.svg",
        ],
        "theta0_deg",
    );
    bad(
        &[
            "plot",
            "frequencies",
            "--set",
            "support.kind=\"rigid\"",
            "--k-h",
            "1:2:3",
            "--out",
            "x.svg",
        ],
        "support.kind",
    );
    bad(
        &["plot", "frequencies", "--k-h", "5:1:3", "--out", "x.svg"],
        "--k-h",
    );
    bad(
        &[
            "plot",
            "frequencies",
            "--set",
            "support.nope=1",
            "--k-h",
            "1:2:3",
            "--out",
            "x.svg",
        ],
        "support.nope",
    );
    assert!(!Path::new("x.svg").exists() && !Path::new("x.jpg").exists());
}

/// A tiny real sweep (the engine's scheduler and backend; 3 θ0 × 3 β_s × 2 λ designs at 3 f_p).
fn tiny_sweep(dir: &Path) {
    let job = qzs_job::Job::parse(
        r#"
[bridge]
length_m = 20.0
[grid]
"support.theta0_deg" = [30.0, 40.0, 50.0]
"support.beta_s" = [0.6, 0.8, 1.0]
"support.lambda_n_s_per_m" = [0.0, 19811.0]
"pedestrian.fp_hz" = [1.5, 2.0, 2.5]
"#,
        &[],
    )
    .unwrap();
    let mut opts = qzs_sweep::SweepOptions::new(dir);
    opts.threads = Some(1);
    let outcome = qzs_sweep::run_sweep(&qzs_sweep::QzsBackend::new(job), &opts).unwrap();
    assert!(outcome.complete);
}

#[test]
fn response_and_heatmap_from_a_sweep() {
    let dir = tempfile::tempdir().unwrap();
    tiny_sweep(dir.path());
    let runs = dir.path().join("runs.parquet");
    let designs = dir.path().join("designs.parquet");
    let (runs_s, designs_s) = (runs.to_str().unwrap(), designs.to_str().unwrap());

    let f = dir.path().join("r.svg");
    let f_s = f.to_str().unwrap();
    // Designs 1 (θ0 30°, β_s 0.6, λ 19811) and 3 (β_s 0.8), plus θ0 = 40°, β_s = 1 by axis values.
    ok(&[
        "plot",
        "response",
        runs_s,
        "--design",
        "1",
        "--design",
        "3",
        "--where",
        "theta0_deg=40,beta_s=1,lambda_n_s_per_m=19811",
        "--label",
        "first",
        "--out",
        f_s,
    ]);
    let s = svg(&f);
    assert_eq!((s.width, s.height), (1000, 600));
    assert_eq!(s.coloured_polylines, 6, "three curves with legend samples");
    assert!(
        s.text.contains("first") && s.text.contains("design 3: θ0=30°, β_s=0.8"),
        "labels"
    );
    assert!(s.text.contains("max. mid-span deflection (mm)"));

    let p = dir.path().join("r.png");
    let p_s = p.to_str().unwrap();
    ok(&[
        "plot",
        "response",
        runs_s,
        "--design",
        "1",
        "--design",
        "3",
        "--percent-vs",
        "1",
        "--response",
        "max_acc_m_s2",
        "--width",
        "800",
        "--height",
        "500",
        "--out",
        p_s,
    ]);
    let (w, h, counts) = png(&p, &PALETTE);
    assert_eq!((w, h), (800, 500));
    assert!(
        counts[0] > 100 && counts[1] > 100 && counts[2] == 0,
        "two curves: {counts:?}"
    );

    let m = dir.path().join("m.svg");
    let m_s = m.to_str().unwrap();
    let out = ok(&[
        "plot",
        "heatmap",
        designs_s,
        "--x",
        "theta0_deg",
        "--y",
        "beta_s",
        "--out",
        m_s,
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("lambda_n_s_per_m not fixed; using 0"));
    // 3 × 3 cells, the 64 colour bar steps, background, bar frame, four legend swatches.
    assert_eq!(
        svg(&m).rects,
        9 + qzs_plot::heatmap::COLORBAR_STEPS + qzs_plot::heatmap::OTHER_RECTS
    );
    let m2 = dir.path().join("m.png");
    ok(&[
        "plot",
        "heatmap",
        designs_s,
        "--x",
        "beta_s",
        "--y",
        "theta0_deg",
        "--fix",
        "lambda_n_s_per_m=19811",
        "--value",
        "f1_hz",
        "--width",
        "900",
        "--height",
        "900",
        "--out",
        m2.to_str().unwrap(),
    ]);
    assert_eq!(png(&m2, &[]).0, 900);

    bad(
        &["plot", "response", runs_s, "--design", "99", "--out", f_s],
        "no rows for design 99",
    );
    bad(
        &[
            "plot",
            "response",
            runs_s,
            "--design",
            "1",
            "--response",
            "max_nope_m",
            "--out",
            f_s,
        ],
        "no column `max_nope_m`",
    );
    bad(
        &[
            "plot",
            "response",
            runs_s,
            "--where",
            "theta0_deg=31",
            "--out",
            f_s,
        ],
        "no design",
    );
    bad(
        &[
            "plot",
            "heatmap",
            designs_s,
            "--x",
            "theta0_deg",
            "--y",
            "beta_s",
            "--fix",
            "lambda_n_s_per_m=5",
            "--out",
            m_s,
        ],
        "values present: 0, 19811",
    );
    bad(
        &[
            "plot",
            "heatmap",
            designs_s,
            "--x",
            "theta0_deg",
            "--y",
            "nope",
            "--out",
            m_s,
        ],
        "no column `nope`",
    );
}
