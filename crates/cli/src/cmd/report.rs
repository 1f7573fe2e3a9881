//! `qzs report DIR [--out FILE.html]`: one self-contained HTML page for a
//! sweep or optimize folder (no network, no scripts, no external fonts; every
//! figure inline SVG): the job (canonical text, hash, engine version,
//! commit), completion and statuses, the best designs per objective,
//! heatmaps over the two leading axes, responses against f_p, the Pareto
//! front of each objective pair and, for optimize folders, the convergence.
//! What it cannot show is listed on the page.

use crate::exit::CliError;
use qzs_plot::heatmap::{self, HeatRequest};
use qzs_plot::response::{self, ResponseRequest};
use qzs_plot::{svg_string, Column, Figure, Group, LineChart, Scatter, Series, Size, Table};
use qzs_solver::crowd::CrowdStatus;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The long `--help` text of `qzs report`.
pub const LONG_ABOUT: &str = "Writes one self-contained HTML page about a finished (or reduced) sweep or optimize \
folder: the job (canonical text, hash, engine version, git commit), completion and statuses, the best \
designs per objective, heatmaps of the worst deflection, acceleration, stroke and comfort class over \
the two leading axes, the response against f_p of the best designs, the Pareto front of each \
objective pair (non-dominated designs marked) and, for optimize folders, the convergence per \
generation. The page loads nothing from the network: figures are inline SVG, no scripts, no fonts. \
It says what it could not show (e.g. no crowd columns, one axis only).\n\n\
Exit codes: 0 written; 2 DIR is not a sweep or optimize folder; 3 the folder has no final tables \
yet (run `qzs reduce DIR` or finish the search).\n\n\
Example:\n  qzs sweep jobs/small-sweep.toml --out out/small\n  qzs report out/small            # writes out/small/report.html\n  qzs report out/opt --out opt.html";

/// Arguments of `qzs report`.
#[derive(clap::Args)]
pub struct Args {
    /// A sweep folder (manifest.json, designs.parquet) or an optimize folder (state.json, evaluations.parquet).
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// The page to write (default DIR/report.html).
    #[arg(long, value_name = "FILE.html")]
    out: Option<PathBuf>,
}

/// Objectives shown by default (design-level names), when present.
const DEFAULT_OBJECTIVES: [&str; 4] = [
    "worst_max_defl_m",
    "worst_max_acc_m_s2",
    "worst_max_stroke_m",
    "crowd_max_acc_m_s2",
];

/// Heatmap values: (column, title).
const HEATMAPS: [(&str, &str); 4] = [
    ("worst_max_defl_m", "worst max. deflection"),
    ("worst_max_acc_m_s2", "worst max. acceleration"),
    (
        "worst_max_stroke_m",
        "worst max. support stroke (larger end)",
    ),
    (
        "comfort_class",
        "comfort class of the worst peak acceleration (CL1 … CL4)",
    ),
];

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn fmt(v: f64) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        qzs_plot::units::short(v)
    }
}

/// The page being built: sections of HTML, figure count and what could not be shown.
struct Page {
    body: String,
    figures: usize,
    missing: Vec<String>,
}

impl Page {
    fn h2(&mut self, title: &str) {
        let _ = writeln!(self.body, "<h2>{}</h2>", esc(title));
    }
    fn p(&mut self, text: &str) {
        let _ = writeln!(self.body, "<p>{}</p>", esc(text));
    }
    fn figure<F: Figure>(&mut self, fig: &F, caption: &str, w: u32, h: u32) {
        let size = Size {
            width_px: w,
            height_px: h,
        };
        match svg_string(fig, size) {
            Ok(svg) => {
                // Drop the XML prolog: the SVG is inline in HTML.
                let svg = match svg.find("<svg") {
                    Some(i) => &svg[i..],
                    None => &svg,
                };
                let _ = writeln!(
                    self.body,
                    "<figure>{svg}<figcaption>{}</figcaption></figure>",
                    esc(caption)
                );
                self.figures += 1;
            }
            Err(e) => self.missing.push(format!("{caption}: {e}")),
        }
    }
    fn table(&mut self, head: &[String], rows: &[Vec<String>]) {
        let mut t = String::from("<table><thead><tr>");
        for h in head {
            let _ = write!(t, "<th>{}</th>", esc(h));
        }
        t.push_str("</tr></thead><tbody>");
        for r in rows {
            t.push_str("<tr>");
            for c in r {
                let _ = write!(t, "<td>{}</td>", esc(c));
            }
            t.push_str("</tr>");
        }
        t.push_str("</tbody></table>");
        self.body.push_str(&t);
        self.body.push('\n');
    }
}

fn read(path: &Path) -> anyhow::Result<Table> {
    Table::read(path).map_err(|e| CliError::refused(format!("{}: {e}", path.display())))
}

fn numbers(t: &Table, name: &str) -> Option<Vec<f64>> {
    t.numbers(name).ok().map(|v| v.to_vec())
}

/// Adds the design-level columns the report shows but the table lacks: the larger stroke and
/// support force of the two ends, the comfort class as a number. A crowd check that stopped
/// (a `crowd_design_status` that is not [`CrowdStatus::integrated`]) keeps a partial peak in
/// `crowd_max_acc_m_s2`; it is not a result, and the page shows it as missing, so that it
/// is never ranked or drawn as one.
fn add_derived(t: &mut Table) {
    let stopped: Option<Vec<bool>> = t.texts("crowd_design_status").ok().map(|st| {
        st.iter()
            .map(|s| {
                s.as_deref()
                    .and_then(CrowdStatus::from_name)
                    .is_some_and(|c| !c.integrated())
            })
            .collect()
    });
    if let (Some(stopped), Some(k)) = (
        stopped,
        t.names.iter().position(|n| n == "crowd_max_acc_m_s2"),
    ) {
        if let Column::Number(v) = &mut t.columns[k] {
            for (x, stop) in v.iter_mut().zip(stopped) {
                if stop {
                    *x = f64::NAN;
                }
            }
        }
    }
    for name in ["worst_max_stroke_m", "worst_max_support_force_n"] {
        if t.has(name) {
            continue;
        }
        let cols = qzs_job::objectives::columns(name);
        let got: Vec<Vec<f64>> = cols.iter().filter_map(|c| numbers(t, c)).collect();
        if got.len() == cols.len() && !got.is_empty() {
            let v = (0..t.rows)
                .map(|i| {
                    qzs_job::objectives::value(name, |c| {
                        cols.iter().position(|x| *x == c).map(|k| got[k][i])
                    })
                })
                .collect();
            t.names.push(name.to_string());
            t.columns.push(Column::Number(v));
        }
    }
}

fn job_section(page: &mut Page, meta: &std::collections::BTreeMap<String, String>, kind: &str) {
    page.h2("Job");
    let get = |k: &str| {
        meta.get(k)
            .cloned()
            .unwrap_or_else(|| "(not recorded)".into())
    };
    page.table(
        &["field".into(), "value".into()],
        &[
            vec!["folder kind".into(), kind.into()],
            vec![
                "job hash (SHA-256 of the canonical text)".into(),
                get("job_hash"),
            ],
            vec!["engine version".into(), get("engine_version")],
            vec!["git commit".into(), get("git_commit")],
            vec!["schema version".into(), get("schema_version")],
        ],
    );
    let _ = writeln!(
        page.body,
        "<details open><summary>canonical job text</summary><pre>{}</pre></details>",
        esc(&get("job_text"))
    );
}

/// Rows where `feasible` holds, the index minimizing `values` (first among equals).
fn argmin(values: &[f64], feasible: &[bool]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, v) in values.iter().enumerate() {
        if feasible[i] && v.is_finite() && best.is_none_or(|b| *v < values[b]) {
            best = Some(i);
        }
    }
    best
}

/// Best-design table and Pareto scatters for a table of designs or evaluations.
fn best_and_front(
    page: &mut Page,
    t: &Table,
    objectives: &[String],
    feasible: &[bool],
    id_cols: &[&str],
    axes: &[String],
    flags: Option<Vec<bool>>,
) -> Vec<(usize, String)> {
    page.h2("Best designs per objective");
    let mut head = vec!["best in".to_string()];
    head.extend(id_cols.iter().map(|c| c.to_string()));
    head.extend(axes.iter().cloned());
    head.extend(objectives.iter().cloned());
    let mut rows = Vec::new();
    let mut best = Vec::new();
    let cols: Vec<Vec<f64>> = objectives
        .iter()
        .map(|o| numbers(t, o).unwrap_or_else(|| vec![f64::NAN; t.rows]))
        .collect();
    // The columns that find the row again in its table (an optimize folder's `index`
    // restarts every generation).
    let ids: Vec<Vec<f64>> = id_cols
        .iter()
        .map(|c| numbers(t, c).unwrap_or_else(|| (0..t.rows).map(|i| i as f64).collect()))
        .collect();
    for (k, o) in objectives.iter().enumerate() {
        let Some(i) = argmin(&cols[k], feasible) else {
            page.missing
                .push(format!("no feasible design has a value of {o}"));
            continue;
        };
        best.push((i, o.clone()));
        let mut r = vec![o.clone()];
        r.extend(ids.iter().map(|v| format!("{}", v[i])));
        for a in axes {
            r.push(numbers(t, a).map_or("–".into(), |v| fmt(v[i])));
        }
        for c in &cols {
            r.push(fmt(c[i]));
        }
        rows.push(r);
    }
    if rows.is_empty() {
        page.p("No feasible design: nothing to rank.");
    } else {
        page.p(&format!(
            "Among {} feasible of {} rows; each objective minimized.",
            feasible.iter().filter(|f| **f).count(),
            t.rows
        ));
        page.table(&head, &rows);
    }

    page.h2("Pareto front");
    if objectives.len() < 2 {
        page.p("One objective only: there is no trade-off to show.");
        page.missing
            .push("a Pareto front (fewer than two objectives)".into());
        return best;
    }
    let flags = flags.unwrap_or_else(|| {
        let pts: Vec<Vec<f64>> = (0..t.rows)
            .map(|i| cols.iter().map(|c| c[i]).collect())
            .collect();
        qzs_table::pareto::non_dominated(&pts, feasible)
    });
    page.p(&format!(
        "{} non-dominated of {} feasible designs in {}.",
        flags.iter().filter(|f| **f).count(),
        feasible.iter().filter(|f| **f).count(),
        objectives.join(", ")
    ));
    for a in 0..objectives.len() {
        for b in a + 1..objectives.len() {
            let pts = |pick: &dyn Fn(usize) -> bool| -> Vec<(f64, f64)> {
                (0..t.rows)
                    .filter(|&i| pick(i))
                    .map(|i| (cols[a][i], cols[b][i]))
                    .collect()
            };
            let fig = Scatter {
                title: format!("{} vs {}", objectives[b], objectives[a]),
                x_label: objectives[a].clone(),
                y_label: objectives[b].clone(),
                groups: vec![
                    Group {
                        label: "feasible".into(),
                        points: pts(&|i| feasible[i] && !flags[i]),
                        radius: 3.0,
                        color: 5,
                    },
                    Group {
                        label: "non-dominated".into(),
                        points: pts(&|i| flags[i]),
                        radius: 5.0,
                        color: 1,
                    },
                ],
            };
            page.figure(
                &fig,
                &format!("Pareto front: {} against {}", objectives[b], objectives[a]),
                800,
                520,
            );
        }
    }
    best
}

fn sweep_report(dir: &Path, page: &mut Page) -> anyhow::Result<String> {
    let manifest = qzs_sweep::Manifest::load(dir)
        .map_err(|e| CliError::bad_input(e.to_string()))?
        .ok_or_else(|| CliError::bad_input("no manifest.json"))?;
    let designs_path = dir.join("designs.parquet");
    if !designs_path.exists() {
        return Err(CliError::refused(format!(
            "{}: a sweep folder without designs.parquet; finish the sweep or run `qzs reduce {}`",
            dir.display(),
            dir.display()
        )));
    }
    let mut designs = read(&designs_path)?;
    add_derived(&mut designs);
    job_section(page, &designs.metadata, "sweep");
    let job = qzs_job::Job::parse(&manifest.job_text, &[]).ok();

    page.h2("Completion and statuses");
    match qzs_sweep::folder_status(dir) {
        Ok(st) => {
            let mut rows = vec![
                vec!["designs".into(), st.designs_total.to_string()],
                vec![
                    "runs committed".into(),
                    format!(
                        "{} of {} ({:.1} %)",
                        st.runs_done,
                        st.runs_total,
                        100.0 * st.fraction_done
                    ),
                ],
                vec!["complete".into(), st.complete.to_string()],
                vec!["final tables current".into(), st.reduced.to_string()],
            ];
            for (s, n) in &st.runs_by_status {
                rows.push(vec![format!("runs {s}"), n.to_string()]);
            }
            page.table(&["".into(), "".into()], &rows);
            if !st.complete {
                page.missing
                    .push("the sweep is not complete: the tables hold the committed part".into());
            } else if !st.reduced {
                page.missing.push(
                    "the final tables are not current (chunks changed since they were written): \
                     run `qzs reduce DIR` and report again"
                        .into(),
                );
            }
        }
        Err(e) => page.missing.push(format!("the folder status ({e})")),
    }
    if let Ok(st) = designs.texts("design_status") {
        let mut counts = std::collections::BTreeMap::<String, usize>::new();
        for s in st {
            *counts.entry(s.clone().unwrap_or_default()).or_default() += 1;
        }
        let rows: Vec<Vec<String>> = counts
            .iter()
            .map(|(k, v)| vec![format!("designs {k}"), v.to_string()])
            .collect();
        page.table(&["design status".into(), "count".into()], &rows);
    }

    let axes: Vec<String> = designs.job_axes.clone().unwrap_or_default();
    let flag = |name: &str| -> Vec<bool> {
        designs
            .bools(name)
            .map(|v| v.iter().map(|b| *b == Some(true)).collect())
            .unwrap_or_else(|_| vec![true; designs.rows])
    };
    let ok: Vec<bool> = designs
        .texts("design_status")
        .map(|v| v.iter().map(|s| s.as_deref() == Some("ok")).collect())
        .unwrap_or_else(|_| vec![true; designs.rows]);
    let (adm, all_ok) = (flag("admissible"), flag("all_ok"));
    let feasible: Vec<bool> = (0..designs.rows)
        .map(|i| ok[i] && adm[i] && all_ok[i])
        .collect();
    let reduce: Vec<String> = job
        .as_ref()
        .map(|j| j.reduce_pareto().to_vec())
        .unwrap_or_default();
    // The crowd columns are always written (schema 4), null where the job has no [crowd].
    let crowd_values = designs
        .numbers("crowd_max_acc_m_s2")
        .is_ok_and(|v| v.iter().any(|x| !x.is_nan()));
    let objectives: Vec<String> = if reduce.len() >= 2 {
        reduce
    } else {
        // A column of nulls is not an objective: every design would be NaN on it and
        // none non-dominated.
        DEFAULT_OBJECTIVES
            .iter()
            .filter(|o| designs.has(o) && (**o != "crowd_max_acc_m_s2" || crowd_values))
            .map(|s| s.to_string())
            .collect()
    };
    if !crowd_values {
        page.missing
            .push("crowd results: designs.parquet has no crowd check values (the job has no [crowd] section)".into());
    }
    let flags = if designs.has(qzs_table::PARETO_COLUMN)
        && job
            .as_ref()
            .is_some_and(|j| j.reduce_pareto() == objectives.as_slice())
    {
        designs
            .bools(qzs_table::PARETO_COLUMN)
            .ok()
            .map(|v| v.iter().map(|b| *b == Some(true)).collect())
    } else {
        None
    };
    let best = best_and_front(
        page,
        &designs,
        &objectives,
        &feasible,
        &["design_id"],
        &axes,
        flags,
    );

    page.h2("Heatmaps over the two leading axes");
    if axes.len() < 2 {
        page.p(&format!(
            "The grid has {} design axis/axes: a heatmap needs two.",
            axes.len()
        ));
        page.missing
            .push("heatmaps (fewer than two design axes)".into());
    } else {
        if axes.len() > 2 {
            page.p(&format!(
                "Further axes ({}) are fixed at the value nearest the middle of their range.",
                axes[2..].join(", ")
            ));
        }
        for (col, title) in HEATMAPS {
            if !designs.has(col) {
                page.missing
                    .push(format!("heatmap of {col} (no such column)"));
                continue;
            }
            let req = HeatRequest {
                x: axes[0].clone(),
                y: axes[1].clone(),
                value: col.into(),
                fix: Vec::new(),
                title: None,
            };
            match heatmap::build(&designs, &req) {
                Ok((mut map, fixed)) => {
                    let fixed: Vec<String> = fixed
                        .iter()
                        .map(|(k, v)| format!("{k} = {}", fmt(*v)))
                        .collect();
                    map.title = if fixed.is_empty() {
                        title.to_string()
                    } else {
                        format!("{title} ({})", fixed.join(", "))
                    };
                    page.figure(&map, &format!("Heatmap: {title}"), 900, 560);
                }
                Err(e) => page.missing.push(format!("heatmap of {col}: {e}")),
            }
        }
    }

    page.h2("Response against the pacing frequency of the best designs");
    let runs_path = dir.join("runs.parquet");
    if best.is_empty() {
        page.p("No best design to show.");
    } else if !runs_path.exists() {
        page.missing
            .push("responses against f_p (no runs.parquet)".into());
    } else {
        let runs = read(&runs_path)?;
        let ids = numbers(&designs, "design_id").unwrap_or_default();
        let mut chosen: Vec<(u64, String)> = Vec::new();
        for (i, o) in &best {
            let id = ids.get(*i).copied().unwrap_or(f64::NAN) as u64;
            match chosen.iter_mut().find(|(d, _)| *d == id) {
                Some((_, l)) => l.push_str(&format!(", {o}")),
                None => chosen.push((id, format!("design {id}: best {o}"))),
            }
        }
        for (resp, title) in [
            ("max_defl_m", "max. mid-span deflection"),
            ("max_acc_m_s2", "max. mid-span acceleration"),
        ] {
            let req = ResponseRequest {
                designs: chosen.iter().map(|c| c.0).collect(),
                labels: chosen.iter().map(|c| c.1.clone()).collect(),
                response: resp.into(),
                percent_vs: None,
                title: Some(format!("{title} against f_p")),
            };
            match response::chart(&runs, &req) {
                Ok(c) => page.figure(
                    &c,
                    &format!("Response: {title} of the best designs"),
                    900,
                    500,
                ),
                Err(e) => page.missing.push(format!("response {resp}: {e}")),
            }
        }
    }
    Ok(format!("sweep {}", dir.display()))
}

fn optimize_report(dir: &Path, page: &mut Page) -> anyhow::Result<String> {
    let eval_path = dir.join("evaluations.parquet");
    if !eval_path.exists() {
        return Err(CliError::refused(format!(
            "{}: an optimize folder without evaluations.parquet; the search has not finished (run the same `qzs optimize` again)",
            dir.display()
        )));
    }
    let mut evals = read(&eval_path)?;
    add_derived(&mut evals);
    let multi = evals.metadata.get("algorithm").map(String::as_str) == Some("nsga2");
    job_section(
        page,
        &evals.metadata,
        if multi {
            "optimize (NSGA-II)"
        } else {
            "optimize (DE + Nelder–Mead)"
        },
    );
    let feasible: Vec<bool> = evals
        .bools("feasible")
        .map(|v| v.iter().map(|b| *b == Some(true)).collect())
        .unwrap_or_else(|_| vec![false; evals.rows]);
    let gens = numbers(&evals, "generation").unwrap_or_default();
    page.h2("Completion and statuses");
    let state: Option<serde_json::Value> = std::fs::read_to_string(dir.join("state.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let mut rows = vec![
        vec!["evaluations".into(), evals.rows.to_string()],
        vec![
            "feasible evaluations".into(),
            feasible.iter().filter(|f| **f).count().to_string(),
        ],
    ];
    if let Some(s) = &state {
        rows.push(vec![
            "generations done".into(),
            s["generations_done"].to_string(),
        ]);
        rows.push(vec![
            "phase".into(),
            s["phase"].as_str().unwrap_or("?").to_string(),
        ]);
    }
    if let Ok(st) = evals.texts("status") {
        let mut counts = std::collections::BTreeMap::<String, usize>::new();
        for s in st {
            *counts.entry(s.clone().unwrap_or_default()).or_default() += 1;
        }
        for (k, v) in counts {
            rows.push(vec![format!("status {k}"), v.to_string()]);
        }
    }
    page.table(&["".into(), "".into()], &rows);
    // The variables the search recorded (a variable may be `k_v_n_per_m`, so the
    // column order cannot tell); folders of engines before 0.6 by that order.
    let vars: Vec<String> = evals
        .metadata
        .get("variables")
        .and_then(|t| serde_json::from_str(t).ok())
        .unwrap_or_else(|| {
            evals
                .names
                .iter()
                .take_while(|n| n.as_str() != "k_v_n_per_m" && n.as_str() != "objective")
                .filter(|n| *n != "generation" && *n != "index")
                .cloned()
                .collect()
        });
    if multi {
        let objectives: Vec<String> = evals
            .metadata
            .get("objectives")
            .and_then(|t| serde_json::from_str(t).ok())
            .unwrap_or_default();
        let flags = evals
            .bools(qzs_table::PARETO_COLUMN)
            .ok()
            .map(|v| v.iter().map(|b| *b == Some(true)).collect());
        best_and_front(
            page,
            &evals,
            &objectives,
            &feasible,
            &["generation", "index"],
            &vars,
            flags,
        );
        page.h2("Convergence");
        match Table::read(&dir.join("history.parquet")) {
            Ok(h) => {
                let g = numbers(&h, "generation").unwrap_or_default();
                let hv = numbers(&h, "hypervolume").unwrap_or_default();
                let reference = h
                    .metadata
                    .get("reference_point")
                    .cloned()
                    .unwrap_or_default();
                let chart = LineChart {
                    title: "hypervolume of the non-dominated feasible set".into(),
                    x_label: "generation".into(),
                    y_label: "hypervolume".into(),
                    series: vec![Series::new("hypervolume", g.into_iter().zip(hv).collect())],
                    ..Default::default()
                };
                page.p(&format!(
                    "Reference point (per objective, in order): {reference}."
                ));
                page.figure(&chart, "Convergence: hypervolume per generation", 900, 450);
            }
            Err(e) => page
                .missing
                .push(format!("the convergence (history.parquet: {e})")),
        }
        page.h2("Response against the pacing frequency of the best designs");
        page.p("A multi-objective search keeps no per-frequency response; simulate a design of pareto.parquet to see one.");
        page.missing
            .push("responses against f_p (not kept by NSGA-II)".into());
    } else {
        let objective = evals
            .metadata
            .get("objective")
            .cloned()
            .unwrap_or_else(|| "objective".into());
        let col = if evals.has("objective") {
            "objective".to_string()
        } else {
            objective.clone()
        };
        let values = numbers(&evals, &col).unwrap_or_default();
        // The single objective under its name, so the tables read like the others.
        let mut t = evals.clone();
        t.names.push(format!("worst_{objective}"));
        t.columns.push(Column::Number(values.clone()));
        best_and_front(
            page,
            &t,
            &[format!("worst_{objective}")],
            &feasible,
            &["generation", "index"],
            &vars,
            None,
        );
        page.h2("Convergence");
        let last = gens.iter().copied().fold(0.0, f64::max) as usize;
        let mut best = f64::INFINITY;
        let mut pts = Vec::new();
        for g in 0..=last {
            for i in 0..evals.rows {
                if gens[i] as usize == g && feasible[i] && values[i] < best {
                    best = values[i];
                }
            }
            pts.push((g as f64, if best.is_finite() { best } else { f64::NAN }));
        }
        let chart = LineChart {
            title: format!("best feasible {objective} so far"),
            x_label: "generation (the last: local refinement)".into(),
            y_label: objective.clone(),
            series: vec![Series::new("best so far", pts)],
            ..Default::default()
        };
        page.figure(
            &chart,
            "Convergence: best objective per generation",
            900,
            450,
        );
        page.h2("Response against the pacing frequency of the best design");
        match Table::read(&dir.join("best_response.parquet")) {
            Ok(r) => {
                let fp = numbers(&r, "fp_hz").unwrap_or_default();
                // A run that stopped has only a partial peak: a gap, not a point.
                let ok: Vec<bool> = r
                    .texts("status")
                    .map(|s| s.iter().map(|s| s.as_deref() == Some("ok")).collect())
                    .unwrap_or_default();
                let stopped = ok.iter().filter(|o| !**o).count();
                if stopped > 0 {
                    page.p(&format!(
                        "{stopped} of the {} pacing frequencies stopped (stroke exceeded or \
                         diverged): gaps in the curves.",
                        fp.len()
                    ));
                }
                for (resp, title) in [
                    ("max_defl_m", "max. mid-span deflection"),
                    ("max_acc_m_s2", "max. mid-span acceleration"),
                ] {
                    let y: Vec<f64> = numbers(&r, resp)
                        .unwrap_or_default()
                        .into_iter()
                        .enumerate()
                        .map(|(i, v)| {
                            if ok.get(i) == Some(&false) {
                                f64::NAN
                            } else {
                                v
                            }
                        })
                        .collect();
                    let chart = LineChart {
                        title: format!("{title} of the best design against f_p"),
                        x_label: "f_p, Hz".into(),
                        y_label: resp.into(),
                        series: vec![Series::new(
                            "best design",
                            fp.iter().copied().zip(y).collect(),
                        )],
                        y_from_zero: true,
                        ..Default::default()
                    };
                    page.figure(
                        &chart,
                        &format!("Response: {title} of the best design"),
                        900,
                        450,
                    );
                }
            }
            Err(e) => page.missing.push(format!(
                "responses against f_p (best_response.parquet: {e})"
            )),
        }
    }
    page.missing
        .push("heatmaps over grid axes (an optimize folder has no grid)".into());
    Ok(format!("optimize {}", dir.display()))
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222}\
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}\
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left}\
th{background:#f3f3f3}pre{background:#f7f7f7;padding:.6em;overflow-x:auto;font-size:.85em}\
figure{margin:1em 0}figure svg{max-width:100%;height:auto}figcaption{font-size:.9em;color:#555}\
.missing{background:#fff6e0;border:1px solid #e8c66a;padding:.4em 1em}";

/// Runs `qzs report`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let dir = &args.dir;
    if !dir.is_dir() {
        return Err(CliError::bad_input(format!(
            "{}: not a folder; give a sweep or optimize output folder",
            dir.display()
        )));
    }
    let mut page = Page {
        body: String::new(),
        figures: 0,
        missing: Vec::new(),
    };
    let what = if dir.join("manifest.json").exists() {
        sweep_report(dir, &mut page)?
    } else if dir.join("state.json").exists() {
        optimize_report(dir, &mut page)?
    } else {
        return Err(CliError::bad_input(format!(
            "{}: not a sweep folder (no manifest.json) or an optimize folder (no state.json)",
            dir.display()
        )));
    };
    let mut html = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>qzs report: {t}</title><style>{STYLE}</style></head><body>\n<h1>qzs report: {t}</h1>\n",
        t = esc(&what)
    );
    html.push_str(&page.body);
    html.push_str("<h2>What this report could not show</h2>\n");
    if page.missing.is_empty() {
        html.push_str("<p>Nothing: every section has its data.</p>\n");
    } else {
        html.push_str("<ul class=\"missing\">");
        for m in &page.missing {
            let _ = write!(html, "<li>{}</li>", esc(m));
        }
        html.push_str("</ul>\n");
    }
    let _ = writeln!(
        html,
        "<p><small>{} figures. Written by qzs {} (commit {}).</small></p></body></html>",
        page.figures,
        qzs_sweep::ENGINE_VERSION,
        qzs_sweep::GIT_COMMIT
    );
    let out = args.out.clone().unwrap_or_else(|| dir.join("report.html"));
    qzs_table::atomic::write_atomic(&out, html.as_bytes())
        .map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?;
    eprintln!(
        "report: wrote {} ({} figures, {} notes on what it could not show)",
        out.display(),
        page.figures,
        page.missing.len()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stopped crowd check's partial peak is not ranked: the smallest crowd value
    /// belongs to a check that stopped, and the best design is the other one.
    #[test]
    fn a_stopped_crowd_check_is_not_ranked() {
        let text = |v: &[&str]| Column::Text(v.iter().map(|s| Some(s.to_string())).collect());
        let mut t = Table {
            path: PathBuf::from("designs.parquet"),
            names: vec![
                "design_id".into(),
                "crowd_design_status".into(),
                "crowd_max_acc_m_s2".into(),
            ],
            columns: vec![
                Column::Number(vec![0.0, 1.0, 2.0]),
                text(&["stroke_exceeded", "stiffened", "diverged"]),
                Column::Number(vec![0.01, 0.4, 0.02]),
            ],
            rows: 3,
            metadata: Default::default(),
            job_axes: None,
        };
        add_derived(&mut t);
        let v = numbers(&t, "crowd_max_acc_m_s2").unwrap();
        assert!(v[0].is_nan() && v[2].is_nan(), "{v:?}");
        assert_eq!(v[1], 0.4);
        assert_eq!(argmin(&v, &[true; 3]), Some(1));
    }
}
