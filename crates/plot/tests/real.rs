//! Figures from small real outputs: a tiny sweep run with the engine's own
//! scheduler and backend, read back from its runs.parquet and designs.parquet.

use qzs_plot::heatmap::{self, HeatRequest, COLORBAR_STEPS, OTHER_RECTS};
use qzs_plot::response::{self, ResponseRequest};
use qzs_plot::{save, PlotError, Size, Table};
use std::path::Path;

const JOB: &str = r#"
[bridge]
length_m = 20.0

[support]
kind = "qzs"

[grid]
"support.theta0_deg" = [30.0, 40.0, 50.0]
"support.beta_s" = [0.6, 0.8, 1.0, 1.2]
"support.lambda_n_s_per_m" = [0.0, 19811.0]
"pedestrian.fp_hz" = { from = 1.5, to = 3.0, count = 4 }
"#;

fn sweep(dir: &Path) -> (Table, Table) {
    let job = qzs_job::Job::parse(JOB, &[]).unwrap();
    let backend = qzs_sweep::QzsBackend::new(job);
    let mut opts = qzs_sweep::SweepOptions::new(dir);
    opts.threads = Some(1);
    let outcome = qzs_sweep::run_sweep(&backend, &opts).unwrap();
    assert!(outcome.complete && outcome.reduced, "{outcome:?}");
    (
        Table::read(&dir.join("runs.parquet")).unwrap(),
        Table::read(&dir.join("designs.parquet")).unwrap(),
    )
}

fn svg_count(path: &Path, tag: &str, skip_black: bool) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    doc.descendants()
        .filter(|n| {
            n.has_tag_name(tag) && !(skip_black && n.attribute("stroke") == Some("#000000"))
        })
        .count()
}

#[test]
fn response_and_heatmap_from_a_real_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let (runs, designs) = sweep(dir.path());
    let keep = std::env::var_os("QZS_PLOT_KEEP").map(std::path::PathBuf::from);
    assert_eq!(runs.rows, 24 * 4);
    assert_eq!(designs.rows, 24);
    // The axes come from the job stored in the files.
    assert_eq!(
        runs.axis_columns(),
        vec!["theta0_deg", "beta_s", "lambda_n_s_per_m"]
    );

    // Designs 1 and 3: θ0 = 30°, β_s = 0.6 and 0.8, λ = 19811 N·s/m.
    let ids = response::select_where(
        &runs,
        &[
            ("theta0_deg".into(), 30.0),
            ("lambda_n_s_per_m".into(), 19811.0),
        ],
    )
    .unwrap();
    assert_eq!(ids, vec![1, 3, 5, 7]);
    let req = ResponseRequest {
        designs: vec![1, 3],
        labels: vec![],
        response: "max_defl_m".into(),
        percent_vs: None,
        title: None,
    };
    let chart = response::chart(&runs, &req).unwrap();
    assert_eq!(
        chart.series[0].label,
        "design 1: θ0=30°, β_s=0.6, λ=19.81 kN·s/m"
    );
    assert!(chart
        .series
        .iter()
        .all(|s| s.points.len() == 4 && s.points.iter().all(|p| p.1 > 0.0)));
    let path = dir.path().join("response.svg");
    save(&chart, &path, Size::default()).unwrap();
    assert_eq!(svg_count(&path, "polyline", true), 4);

    let e = response::chart(
        &runs,
        &ResponseRequest {
            designs: vec![99],
            ..req
        },
    )
    .unwrap_err();
    assert!(
        matches!(e, PlotError::UnknownDesign { design_id: 99, .. }),
        "{e}"
    );

    // θ0 × β_s at λ = 19811; β_s = 1.2 is outside the window.
    let hr = HeatRequest {
        x: "theta0_deg".into(),
        y: "beta_s".into(),
        value: "worst_max_defl_m".into(),
        fix: vec![("lambda_n_s_per_m".into(), 19811.0)],
        title: None,
    };
    let (map, auto) = heatmap::build(&designs, &hr).unwrap();
    assert!(auto.is_empty());
    assert_eq!((map.xs.len(), map.ys.len()), (3, 4));
    let inadmissible = map.cells.iter().filter(|c| !c.admissible).count();
    assert!(
        inadmissible >= 3,
        "β_s 0.6 and 1.2 rows are outside [0.7, 1]: {inadmissible}"
    );
    let path = dir.path().join("heatmap.svg");
    save(&map, &path, Size::default()).unwrap();
    assert_eq!(
        svg_count(&path, "rect", false),
        12 + COLORBAR_STEPS + OTHER_RECTS
    );
    if let Some(k) = &keep {
        save(&map, &k.join("real-heatmap.png"), Size::default()).unwrap();
        save(&chart, &k.join("real-response.png"), Size::default()).unwrap();
    }

    // λ left open: fixed at the value nearest the middle (the lower of two).
    let (_, auto) = heatmap::build(&designs, &HeatRequest { fix: vec![], ..hr }).unwrap();
    assert_eq!(auto, vec![("lambda_n_s_per_m".to_string(), 0.0)]);
}
