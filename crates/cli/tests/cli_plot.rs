//! `qzs plot`: every kind rendered from small real outputs of the binary
//! (a `simulate --out`, a tiny sweep), checked as files: valid SVG (XML)
//! or PNG of the requested size with the expected number of curves or
//! cells; bad input exits 2 with a clear message.

use std::path::Path;
use std::process::{Command, Output};

fn qzs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qzs")).args(args).output().expect("qzs runs")
}

fn ok(args: &[&str]) -> Output {
    let out = qzs(args);
    assert!(out.status.success(), "qzs {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    out
}

fn bad(args: &[&str], needle: &str) {
    let out = qzs(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "qzs {args:?}: {err}");
    assert!(err.contains(needle), "qzs {args:?}: `{needle}` not in: {err}");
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
    let count = |f: &dyn Fn(roxmltree::Node) -> bool| doc.descendants().filter(|n| n.is_element() && f(*n)).count();
    Svg {
        width: root.attribute("width").unwrap().parse().unwrap(),
        height: root.attribute("height").unwrap().parse().unwrap(),
        coloured_polylines: count(&|n| n.has_tag_name("polyline") && n.attribute("stroke") != Some("#000000")),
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
    let counts = colours.iter().map(|c| px.iter().filter(|p| p[..3] == c[..]).count()).collect();
    (info.width, info.height, counts)
}

/// The first five series colours of qzs-plot's palette.
const PALETTE: [[u8; 3]; 5] = [[0, 114, 178], [213, 94, 0], [0, 158, 115], [204, 121, 167], [230, 159, 0]];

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
    ok(&["plot", "frequencies", "--set", "support.theta0_deg=30", "--k-h", "200000:1800000:33", "--out", f_s]);
    let s = svg(&f);
    assert_eq!((s.width, s.height), (1000, 600));
    // f1..f4 and the k_h,QZSS line, each with its legend sample.
    assert_eq!(s.coloured_polylines, 10);
    assert!(s.text.contains("k_h,QZSS = 1220 kN/m"), "marker label");
    assert!(s.text.contains("(kN/m)") && s.text.contains("(Hz)"));

    let p = dir.path().join("f.png");
    let p_s = p.to_str().unwrap();
    ok(&["plot", "frequencies", "--set", "solver.modes=3", "--beta-s", "0.2:1.0:21", "--width", "700", "--height", "450", "--out", p_s]);
    let (w, h, counts) = png(&p, &PALETTE);
    assert_eq!((w, h), (700, 450));
    assert!(counts[..3].iter().all(|&c| c > 100), "three modes drawn: {counts:?}");
    assert_eq!(counts[3], 0, "no fourth mode: {counts:?}");
}

#[test]
fn history_from_simulate_out() {
    let dir = tempfile::tempdir().unwrap();
    let th = dir.path().join("th.parquet");
    let th_s = th.to_str().unwrap();
    ok(&["simulate", "--set", "pedestrian.fp_hz=2.5", "--set", "bridge.length_m=20", "--out", th_s]);
    let f = dir.path().join("h.svg");
    let f_s = f.to_str().unwrap();
    ok(&["plot", "history", th_s, "--out", f_s, "--height", "800"]);
    let s = svg(&f);
    assert_eq!((s.width, s.height), (1000, 800));
    // Two panels, each the signal and its running RMS with legend samples.
    assert_eq!(s.coloured_polylines, 8);
    assert!(s.text.contains("w(L/2) (mm)") && s.text.contains("acceleration (m/s²)") && s.text.contains("time t (s)"));
    assert!(s.text.contains("running RMS over [0, t]"));
    let p = dir.path().join("h.png");
    let p_s = p.to_str().unwrap();
    ok(&["plot", "history", th_s, "--window", "1.5", "--out", p_s, "--width", "640", "--height", "640"]);
    assert_eq!(png(&p, &[]).0, 640);
    bad(&["plot", "history", th_s, "--window", "0", "--out", p_s], "--window");
}

#[test]
fn bad_input_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let th = dir.path().join("th.parquet");
    let th_s = th.to_str().unwrap();
    ok(&["simulate", "--set", "bridge.length_m=20", "--out", th_s]);
    bad(&["plot", "history", th_s, "--out", "x.jpg"], ".svg or .png");
    bad(&["plot", "history", "/nonexistent/th.parquet", "--out", "x.svg"], "/nonexistent/th.parquet");
    bad(&["plot", "history", th_s, "--out", "x.svg", "--width", "5"], "--width");
    // A time history has no runs columns.
    bad(&["plot", "response", th_s, "--design", "0", "--out", "x.svg"], "no column `design_id`");
    bad(&["plot", "heatmap", th_s, "--x", "theta0_deg", "--y", "beta_s", "--out", "x.svg"], "theta0_deg");
    bad(&["plot", "frequencies", "--set", "support.kind=\"rigid\"", "--k-h", "1:2:3", "--out", "x.svg"], "support.kind");
    bad(&["plot", "frequencies", "--k-h", "5:1:3", "--out", "x.svg"], "--k-h");
    bad(&["plot", "frequencies", "--set", "support.nope=1", "--k-h", "1:2:3", "--out", "x.svg"], "support.nope");
    assert!(!Path::new("x.svg").exists() && !Path::new("x.jpg").exists());
}
