//! `qzs report`: the page of a sweep folder and of an optimize folder, opened in a real
//! headless Chromium (docs/testing.md): no console error, no failed resource load, every figure
//! and heading present, a screenshot that is not blank. Without Chromium the browser checks
//! are skipped with a message, except under `CI=true`, where they fail.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{ok, run, write_job};

/// The Chromium binary: `QZS_CHROMIUM`, else `chromium` or `chromium-browser` on PATH.
fn chromium() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("QZS_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser"] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Chromium, or `None` with a message (a failure under CI).
fn browser_or_skip(what: &str) -> Option<PathBuf> {
    match chromium() {
        Some(p) => Some(p),
        None if std::env::var("CI").as_deref() == Ok("true") => {
            panic!(
                "CI=true but no chromium on PATH: .ci/run installs it (apt-get install chromium)"
            )
        }
        None => {
            eprintln!("skipping the browser checks of {what}: no chromium on PATH (apt-get install chromium, or set QZS_CHROMIUM)");
            None
        }
    }
}

struct Rendered {
    dom: String,
    /// Console messages and failed loads.
    errors: Vec<String>,
    png: Vec<u8>,
}

fn render(browser: &Path, page: &Path, tmp: &Path) -> Rendered {
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    let profile = tmp.join("chromium-profile");
    let base = |c: &mut Command| {
        c.args([
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.display()));
    };
    let mut c = Command::new(browser);
    base(&mut c);
    let o = c
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .expect("chromium runs");
    assert!(
        o.status.success(),
        "chromium --dump-dom failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let dom = String::from_utf8_lossy(&o.stdout).into_owned();
    let mut log = String::from_utf8_lossy(&o.stderr).into_owned();
    let shot = tmp.join("shot.png");
    let mut c = Command::new(browser);
    base(&mut c);
    let o = c
        .arg("--window-size=1280,2000")
        .arg(format!("--screenshot={}", shot.display()))
        .arg(&url)
        .output()
        .expect("chromium runs");
    assert!(
        o.status.success(),
        "chromium --screenshot failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    log.push_str(&String::from_utf8_lossy(&o.stderr));
    let errors = log
        .lines()
        .filter(|l| {
            l.contains(":CONSOLE:") || l.contains("ERR_FILE_NOT_FOUND") || l.contains("net::ERR")
        })
        .map(str::to_string)
        .collect();
    Rendered {
        dom,
        errors,
        png: std::fs::read(&shot).expect("a screenshot"),
    }
}

/// Fraction of pixels of a PNG that are not (nearly) white.
fn non_white_fraction(png_bytes: &[u8]) -> f64 {
    let dec = png::Decoder::new(png_bytes);
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let px = &buf[..info.buffer_size()];
    let n = px.len() / ch;
    let dark = px
        .chunks(ch)
        .filter(|p| p.iter().take(3.min(ch)).any(|v| *v < 235))
        .count();
    dark as f64 / n as f64
}

/// Runs `qzs optimize JOB` into DIR/o on two threads, then `qzs report` of it into DIR/NAME;
/// returns the page's path and text.
fn optimize_and_report(dir: &Path, job: &str, name: &str) -> (PathBuf, String) {
    let out = dir.join("o");
    ok(&run(&[
        "optimize",
        job,
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
    ]));
    let page = dir.join(name);
    ok(&run(&[
        "report",
        out.to_str().unwrap(),
        "--out",
        page.to_str().unwrap(),
    ]));
    let html = std::fs::read_to_string(&page).unwrap();
    (page, html)
}

fn check_page(page: &Path, tmp: &Path, headings: &[&str], min_svg: usize) {
    let html = std::fs::read_to_string(page).unwrap();
    // (The SVG namespace `xmlns="http://www.w3.org/2000/svg"` is a name, not a load.)
    for bad in [
        "<script",
        "<link",
        "<img",
        "<iframe",
        "src=\"",
        "href=\"http",
        "@import",
        "url(",
    ] {
        assert!(!html.contains(bad), "self-contained: found {bad}");
    }
    for h in headings {
        assert!(html.contains(&format!("<h2>{h}</h2>")), "heading {h}");
    }
    assert!(
        html.matches("<svg").count() >= min_svg,
        "{} figures",
        html.matches("<svg").count()
    );
    let Some(browser) = browser_or_skip(&page.display().to_string()) else {
        return;
    };
    let r = render(&browser, page, tmp);
    assert!(
        r.errors.is_empty(),
        "console errors or failed loads: {:#?}",
        r.errors
    );
    assert!(
        r.dom.matches("<svg").count() >= min_svg,
        "every figure in the DOM"
    );
    for h in headings {
        assert!(
            r.dom.contains(&format!("<h2>{h}</h2>")),
            "heading {h} in the DOM"
        );
    }
    let f = non_white_fraction(&r.png);
    assert!(f > 0.02, "the screenshot is not blank: {f:.3} non-white");
}

const SWEEP: &str = r#"[pedestrian]
load_model = "force"
[solver]
modes = 2
[grid]
"support.theta0_deg" = [25.0, 35.0, 45.0]
"support.beta_s" = [0.6, 0.8, 1.0]
"support.lambda_n_s_per_m" = [0.0, 40000.0]
"pedestrian.fp_hz" = { from = 1.6, to = 2.4, count = 3 }
[reduce]
pareto = ["worst_max_defl_m", "worst_max_acc_m_s2", "worst_max_stroke_m"]
"#;

#[test]
fn the_report_of_a_sweep_renders_in_a_browser_with_every_figure() {
    let t = tempfile::tempdir().unwrap();
    let job = write_job(t.path(), "job.toml", SWEEP);
    let out = t.path().join("o");
    ok(&run(&[
        "sweep",
        &job,
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
    ]));
    let o = run(&["report", out.to_str().unwrap()]);
    ok(&o);
    let page = out.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(
        html.contains(&qzs_job::Job::parse(SWEEP, &[]).unwrap().hash()),
        "job hash"
    );
    assert!(html.contains("crowd"), "says that it has no crowd columns");
    // 4 heatmaps + 3 Pareto pairs + 2 responses.
    check_page(
        &page,
        t.path(),
        &[
            "Job",
            "Completion and statuses",
            "Best designs per objective",
            "Pareto front",
            "Heatmaps over the two leading axes",
            "Response against the pacing frequency of the best designs",
            "What this report could not show",
        ],
        9,
    );
    if let Ok(dest) = std::env::var("QZS_REPORT_SCREENSHOT") {
        // Used to refresh docs/img/report.png.
        if let Some(b) = chromium() {
            let r = render(&b, &page, t.path());
            std::fs::write(dest, r.png).unwrap();
        }
    }
}

#[test]
fn the_report_of_an_optimize_folder_renders_with_its_front_and_convergence() {
    let t = tempfile::tempdir().unwrap();
    let job = write_job(
        t.path(),
        "job.toml",
        r#"[pedestrian]
load_model = "force"
[optimize]
objectives = ["worst_max_defl_m", "worst_max_acc_m_s2", "worst_max_stroke_m"]
population = 8
generations = 3
fp_hz = { from = 1.8, to = 2.2, count = 2 }
[optimize.variables]
"support.theta0_deg" = [25.0, 55.0]
"support.beta_s" = [0.7, 1.0]
"support.lambda_n_s_per_m" = [0.0, 5.0e4]
"#,
    );
    let (page, html) = optimize_and_report(t.path(), &job, "opt.html");
    assert!(
        html.contains("<th>best in</th><th>generation</th><th>index</th>"),
        "a best design is found again by (generation, index)"
    );
    // 3 Pareto pairs + the hypervolume.
    check_page(
        &page,
        t.path(),
        &[
            "Job",
            "Completion and statuses",
            "Best designs per objective",
            "Pareto front",
            "Convergence",
        ],
        4,
    );
}

/// Without `[reduce] pareto` the page's front is over the default objectives that have
/// values: the crowd column, null without `[crowd]`, is left out, so that the front is
/// not empty.
#[test]
fn the_report_of_a_sweep_without_pareto_or_crowd_has_a_front() {
    let t = tempfile::tempdir().unwrap();
    let text = SWEEP.split("[reduce]").next().unwrap();
    let job = write_job(t.path(), "job.toml", text);
    let out = t.path().join("o");
    ok(&run(&["sweep", &job, "--out", out.to_str().unwrap()]));
    ok(&run(&["report", out.to_str().unwrap()]));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let objectives = "worst_max_defl_m, worst_max_acc_m_s2, worst_max_stroke_m.";
    let line = html
        .lines()
        .find(|l| l.contains(" non-dominated of ") && l.contains(objectives))
        .unwrap_or_else(|| panic!("a front over {objectives}"));
    let n: usize = line
        .split(" non-dominated of ")
        .next()
        .and_then(|s| s.rsplit(|c: char| !c.is_ascii_digit()).next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("a count in {line}"));
    assert!(n > 0, "{line}");
}

#[test]
fn bad_folders_are_refused_with_the_cli_exit_codes() {
    let t = tempfile::tempdir().unwrap();
    let o = run(&["report", t.path().join("nothing").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&["report", t.path().to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a sweep folder"));
    let opt = t.path().join("opt");
    std::fs::create_dir(&opt).unwrap();
    std::fs::write(opt.join("state.json"), "{}").unwrap();
    let o = run(&["report", opt.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("evaluations.parquet"));
}

#[test]
fn the_browser_check_catches_a_console_error() {
    let t = tempfile::tempdir().unwrap();
    let Some(b) = browser_or_skip("the console-error self-test") else {
        return;
    };
    let page = t.path().join("bad.html");
    std::fs::write(
        &page,
        "<html><body><h2>x</h2><script>notDefined();</script></body></html>",
    )
    .unwrap();
    let r = render(&b, &page, t.path());
    assert!(!r.errors.is_empty(), "a console error is seen");
}

#[test]
fn report_help_has_a_long_description_with_an_example() {
    let o = run(&["report", "--help"]);
    ok(&o);
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("Example") && s.contains("--out"), "{s}");
}

/// A single-objective search (differential evolution + Nelder–Mead): its page shows every
/// variable (`k_v_n_per_m` among them, which a guess by column order lost), its
/// convergence and the best design's responses, and misses only a front (one objective)
/// and the grid's heatmaps.
#[test]
fn the_report_of_a_single_objective_search_names_every_variable() {
    let t = tempfile::tempdir().unwrap();
    let job = write_job(
        t.path(),
        "job.toml",
        r#"[pedestrian]
load_model = "force"
[support]
kind = "linear"
[solver]
modes = 2
[optimize]
objective = "max_defl_m"
population = 5
generations = 2
local_max_evaluations = 6
fp_hz = { from = 1.8, to = 2.2, count = 2 }
response_fp_hz = { from = 1.5, to = 3.0, count = 4 }
[optimize.variables]
"support.k_v_n_per_m" = [2.0e5, 8.0e5]
"support.lambda_n_s_per_m" = [0.0, 5.0e4]
"#,
    );
    let (page, html) = optimize_and_report(t.path(), &job, "de.html");
    for v in ["k_v_n_per_m", "lambda_n_s_per_m"] {
        assert!(
            html.contains(&format!("<th>{v}</th>")),
            "variable {v} in the best table"
        );
    }
    let missing = html
        .split("<h2>What this report could not show</h2>")
        .nth(1)
        .unwrap_or("");
    assert_eq!(missing.matches("<li>").count(), 2, "{missing}");
    assert!(
        missing.contains("fewer than two objectives") && missing.contains("has no grid"),
        "only the front of one objective and the grid's heatmaps: {missing}"
    );
    check_page(
        &page,
        t.path(),
        &[
            "Job",
            "Convergence",
            "Response against the pacing frequency of the best design",
        ],
        3,
    );
}
