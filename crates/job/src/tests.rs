//! Unit tests of job parsing, layering, canonical text and ids.

use super::*;
use qzs_solver::{LoadModel, SupportKind};

fn parse(text: &str) -> Result<Job, JobError> {
    Job::parse(text, &[])
}

fn with_sets(text: &str, sets: &[&str]) -> Result<Job, JobError> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Job::parse(text, &sets)
}

#[test]
fn empty_file_is_the_default_model() {
    let job = parse("").unwrap();
    assert_eq!(job.model, Model::default());
    // The built-in default job is the empty file with the crowd check of TC2.
    assert_eq!(job.model, Job::default_job().model);
    assert!(job.crowd.is_none() && !job.has_crowd());
    assert_eq!(
        Job::default_job().crowd,
        Some(qzs_solver::crowd::Crowd::default())
    );
    assert_eq!(job.grid, Grid::study_default());
    assert!(job.optimize_table().is_none());
    assert_eq!(job.source_text(), "");
}

#[test]
fn spelling_out_every_default_gives_the_same_job_and_hash() {
    let text = r#"
[bridge]
length_m = 50.0
mass_per_length_kg_per_m = 500.0
bending_stiffness_n_m2 = 5.1e9
damping_ratio = 0.004
gravity_m_per_s2 = 9.81

[pedestrian]
mass_kg = 73.85
fp_hz = 2.0
harmonics = 4
phases_rad = [0.0, 0.0, 0.0, 0.0]
load_model = "mass"
step_length_m = 0.75
tail_s = 2.0
transfer_s = "step"

[support]
kind = "qzs"
k_v_n_per_m = "analytic"
bar_length_m = 0.5
bars = 3
theta0_deg = 42.5
beta_s = 1.0
lambda_n_s_per_m = 19811.0
admissible_beta_s = [0.7, 1.0]

[solver]
modes = 4
rtol = 1e-6

[grid]
"support.theta0_deg" = { from = 5.0, to = 60.0, step = 2.5 }
"support.beta_s" = { from = 0.7, to = 1.0, count = 31 }
"support.lambda_n_s_per_m" = { from = 0.0, to = 50000.0, count = 26 }
"pedestrian.fp_hz" = { from = 1.5, to = 3.0, step = 0.03 }
"#;
    let job = parse(text).unwrap();
    let default = parse("").unwrap();
    assert_eq!(job, default);
    assert_eq!(job.hash(), default.hash());
    assert_eq!(job.source_text(), text);
}

#[test]
fn every_key_is_parsed_into_the_model() {
    let text = r#"
[bridge]
length_m = 40
mass_per_length_kg_per_m = 600.0
bending_stiffness_n_m2 = 4e9
damping_ratio = 0.01
gravity_m_per_s2 = 9.8

[pedestrian]
mass_kg = 80.0
fp_hz = 1.8
harmonics = 2
phases_rad = [0.0, 0.1]
load_model = "mass-convective"
speed_m_per_s = 1.3
tail_s = 3.0
transfer_s = 0.5

[support]
kind = "qzs"
k_v_n_per_m = 3.5e5
bar_length_m = 0.4
bars = 4
theta0_deg = 30
k_h_n_per_m = 5e5
lambda_n_s_per_m = 1000
admissible_beta_s = [0.6, 0.95]
stroke_limit_m = 0.05
static_load_n = 100000

[support.right]
kind = "linear"
lambda_n_s_per_m = 2000

[solver]
modes = 6
rtol = 1e-6
"#;
    let m = parse(text).unwrap().model;
    assert_eq!(m.bridge.length_m, 40.0);
    assert_eq!(m.bridge.mass_per_length_kg_per_m, 600.0);
    assert_eq!(m.bridge.bending_stiffness_n_m2, 4e9);
    assert_eq!(m.bridge.damping_ratio, 0.01);
    assert_eq!(m.bridge.gravity_m_per_s2, 9.8);
    let p = &m.pedestrian;
    assert_eq!(p.mass_kg, 80.0);
    assert_eq!(p.fp_hz, 1.8);
    assert_eq!(p.harmonics, 2);
    assert_eq!(p.phases_rad, vec![0.0, 0.1, 0.0, 0.0]);
    assert_eq!(p.load_model, LoadModel::MassConvective);
    assert_eq!(p.speed, Speed::Constant(1.3));
    assert_eq!(p.tail_s, 3.0);
    assert_eq!(p.transfer, qzs_solver::Transfer::Seconds(0.5));
    let l = &m.left;
    assert_eq!(l.kind, SupportKind::Qzs);
    assert_eq!(l.k_v, VerticalStiffness::Value(3.5e5));
    assert_eq!(l.bar_length_m, 0.4);
    assert_eq!(l.bars, 4);
    assert_eq!(l.theta0_rad, 30f64.to_radians());
    assert_eq!(l.k_h, HorizontalStiffness::Value(5e5));
    assert_eq!(l.lambda_n_s_per_m, 1000.0);
    assert_eq!(l.admissible_beta_s, [0.6, 0.95]);
    assert_eq!(l.stroke_limit_m, Some(0.05));
    assert_eq!(l.static_load_n, Some(100000.0));
    let r = &m.right;
    assert_eq!(r.kind, SupportKind::Linear);
    assert_eq!(r.lambda_n_s_per_m, 2000.0);
    assert_eq!(r.k_v, VerticalStiffness::Value(3.5e5));
    assert_eq!(r.stroke_limit_m, Some(0.05));
    assert_eq!(m.solver.modes, 6);
    assert_eq!(m.solver.rtol, 1e-6);
}

#[test]
fn set_overrides_the_file_with_toml_values() {
    let job = with_sets(
        "[support]\ntheta0_deg = 30.0\n",
        &[
            "support.kind=\"linear\"",
            "support.k_v_n_per_m=0",
            "pedestrian.phases_rad=[0.0,0.1,0,0]",
            "solver.modes=6",
            "support.left.lambda_n_s_per_m=5",
            "bridge.length_m = 45.5",
        ],
    )
    .unwrap();
    let m = &job.model;
    assert_eq!(m.left.kind, SupportKind::Linear);
    assert_eq!(m.right.k_v, VerticalStiffness::Value(0.0));
    assert_eq!(m.pedestrian.phases_rad, vec![0.0, 0.1, 0.0, 0.0]);
    assert_eq!(m.solver.modes, 6);
    assert_eq!(m.left.lambda_n_s_per_m, 5.0);
    assert_eq!(m.right.lambda_n_s_per_m, 19811.0);
    assert_eq!(m.bridge.length_m, 45.5);
    // Bare words are strings.
    let job = with_sets("", &["support.kind=rigid", "support.k_v_n_per_m=analytic"]).unwrap();
    assert_eq!(job.model.left.kind, SupportKind::Rigid);
}

#[test]
fn alternatives_replace_each_other_across_layers() {
    let m = with_sets("", &["pedestrian.speed_m_per_s=1.2"])
        .unwrap()
        .model;
    assert_eq!(m.pedestrian.speed, Speed::Constant(1.2));
    assert_eq!(m.pedestrian.speed_m_per_s(), 1.2);
    let m = with_sets(
        "[support]\nbeta_s = 0.8\n",
        &["support.k_h_n_per_m=414523.72"],
    )
    .unwrap()
    .model;
    assert_eq!(m.left.k_h, HorizontalStiffness::Value(414523.72));
    assert_eq!(m.right.k_h, HorizontalStiffness::Value(414523.72));
    let m = with_sets(
        "[pedestrian]\nspeed_m_per_s = 1.0\n",
        &["pedestrian.step_length_m=0.7"],
    )
    .unwrap()
    .model;
    assert_eq!(m.pedestrian.speed, Speed::StepLength(0.7));
    // One end overrides the shared value.
    let m = parse("[support]\nbeta_s = 0.8\n[support.left]\nk_h_n_per_m = 3e5\n")
        .unwrap()
        .model;
    assert_eq!(m.left.k_h, HorizontalStiffness::Value(3e5));
    assert_eq!(m.right.k_h, HorizontalStiffness::BetaS(0.8));
}

#[test]
fn both_alternatives_in_one_layer_is_an_error() {
    let e = parse("[pedestrian]\nstep_length_m = 0.7\nspeed_m_per_s = 1.2\n").unwrap_err();
    assert!(
        matches!(&e, JobError::Conflict { a, b } if a == "pedestrian.step_length_m" && b == "pedestrian.speed_m_per_s"),
        "{e}"
    );
    let e = parse("[support]\nbeta_s = 0.9\nk_h_n_per_m = 4e5\n").unwrap_err();
    assert!(matches!(e, JobError::Conflict { .. }), "{e}");
    let e = with_sets("", &["support.beta_s=0.9", "support.k_h_n_per_m=4e5"]).unwrap_err();
    assert!(
        e.to_string().contains("support.beta_s") && e.to_string().contains("support.k_h_n_per_m"),
        "{e}"
    );
}

fn err(text: &str, sets: &[&str]) -> String {
    with_sets(text, sets).unwrap_err().to_string()
}

#[test]
fn bad_values_name_the_key_the_value_and_what_is_allowed() {
    let e = err("", &["support.kind=\"linear\"", "support.k_v_n_per_m=-5"]);
    assert!(
        e.contains("support.k_v_n_per_m") && e.contains("-5") && e.contains("≥ 0"),
        "{e}"
    );
    let e = err("", &["support.theta0_deg=95"]);
    assert!(
        e.contains("support.theta0_deg = 95") && e.contains("90"),
        "{e}"
    );
    let e = err("", &["support.theta0_deg=0"]);
    assert!(e.contains("support.theta0_deg"), "{e}");
    let e = err("[support.left]\nbar_length_m = 0\n", &[]);
    assert!(
        e.contains("support.left.bar_length_m = 0") && e.contains("> 0"),
        "{e}"
    );
    let e = err("", &["pedestrian.fp_hz=0"]);
    assert!(e.contains("pedestrian.fp_hz = 0"), "{e}");
    let e = err("", &["bridge.length_m=nan"]);
    assert!(e.contains("bridge.length_m = nan"), "{e}");
    let e = err("", &["bridge.length_m=inf"]);
    assert!(e.contains("bridge.length_m = inf"), "{e}");
    let e = err("", &["pedestrian.harmonics=5"]);
    assert!(
        e.contains("pedestrian.harmonics = 5") && e.contains("0 to 4"),
        "{e}"
    );
    let e = err("", &["pedestrian.harmonics=-1"]);
    assert!(e.contains("pedestrian.harmonics"), "{e}");
    let e = err("", &["solver.modes=0"]);
    assert!(e.contains("solver.modes = 0"), "{e}");
    let e = err("", &["support.kind=\"magic\""]);
    assert!(
        e.contains("support.kind = \"magic\"") && e.contains("\"rigid\", \"linear\", \"qzs\""),
        "{e}"
    );
    let e = err("", &["pedestrian.load_model=\"walk\""]);
    assert!(
        e.contains("\"force\", \"mass\", \"mass-convective\""),
        "{e}"
    );
    let e = err("", &["support.k_h_n_per_m=-1"]);
    assert!(e.contains("support.k_h_n_per_m = -1"), "{e}");
    let e = err("", &["support.lambda_n_s_per_m=-1"]);
    assert!(e.contains("support.lambda_n_s_per_m = -1"), "{e}");
    let e = err("", &["support.admissible_beta_s=[1.0, 0.7]"]);
    assert!(e.contains("support.admissible_beta_s"), "{e}");
    let e = err("", &["pedestrian.speed_m_per_s=0"]);
    assert!(e.contains("pedestrian.speed_m_per_s = 0"), "{e}");
    let e = err("", &["pedestrian.phases_rad=[0,0,0,0,0]"]);
    assert!(e.contains("pedestrian.phases_rad"), "{e}");
    let e = err("", &["solver.rtol=0"]);
    assert!(e.contains("solver.rtol"), "{e}");
    let e = err("", &["bridge.damping_ratio=1"]);
    assert!(e.contains("bridge.damping_ratio"), "{e}");
}

#[test]
fn wrong_types_name_the_key() {
    let e = parse("[bridge]\nlength_m = \"long\"\n").unwrap_err();
    assert_eq!(
        e,
        JobError::WrongType {
            key: "bridge.length_m".into(),
            expected: "a number".into(),
            found: "\"long\"".into()
        }
    );
    let e = err("[support]\nbars = 2.5\n", &[]);
    assert!(e.contains("support.bars") && e.contains("integer"), "{e}");
    let e = err("[support]\nk_v_n_per_m = \"auto\"\n", &[]);
    assert!(
        e.contains("support.k_v_n_per_m") && e.contains("analytic"),
        "{e}"
    );
    let e = err("bridge = 5\n", &[]);
    assert!(e.contains("bridge") && e.contains("table"), "{e}");
    let e = err("[support]\nleft = 1\n", &[]);
    assert!(e.contains("support.left"), "{e}");
}

#[test]
fn unknown_keys_suggest_the_nearest() {
    let e = with_sets("", &["bridge.lenght_m=50"]).unwrap_err();
    assert_eq!(
        e,
        JobError::UnknownKey {
            key: "bridge.lenght_m".into(),
            suggestion: Some("bridge.length_m".into())
        }
    );
    assert!(e.to_string().contains("did you mean bridge.length_m?"));
    let e = err("[brige]\nlength_m = 50\n", &[]);
    assert!(e.contains("did you mean bridge?"), "{e}");
    let e = err("[support.middle]\nkind = \"qzs\"\n", &[]);
    assert!(e.contains("support.middle"), "{e}");
    let e = err("[pedestrian]\nfp = 2.0\n", &[]);
    assert!(e.contains("pedestrian.fp"), "{e}");
    let e = err("length_m = 50\n", &[]);
    assert!(e.contains("did you mean bridge.length_m?"), "{e}");
    let e = err("", &["nonsense"]);
    assert!(e.contains("--set nonsense"), "{e}");
    let e = err("", &["grid.x=[1]"]);
    assert!(e.contains("[grid]"), "{e}");
    let e = err("[bridge\n", &[]);
    assert!(e.contains("not valid TOML"), "{e}");
}

#[test]
fn ignored_support_keys_are_not_checked() {
    // Rigid: every support key but kind is ignored.
    let job = parse("[support]\nkind = \"rigid\"\ntheta0_deg = 95\nbar_length_m = -1\n").unwrap();
    assert_eq!(job.model.left.kind, SupportKind::Rigid);
    assert_eq!(job.model.left.bar_length_m, 0.5);
    // The bar count too, from a file or --set (a QZS support refuses 0, see below).
    let job = with_sets(
        "[support]\nkind = \"rigid\"\nbars = 0\n",
        &["support.bars=0"],
    )
    .unwrap();
    assert_eq!(job.model.left.bars, qzs_solver::Support::default().bars);
    // Linear with a given k_v: the QZS-only keys are ignored.
    let job = parse(
        "[support]\nkind = \"linear\"\nk_v_n_per_m = 1e5\ntheta0_deg = 95\nbeta_s = -2\nbars = 0\n",
    )
    .unwrap();
    assert_eq!(job.model.left.k_v, VerticalStiffness::Value(1e5));
    // ... but the kind axis of a grid makes them relevant again.
    let e = parse("[support]\nkind = \"rigid\"\ntheta0_deg = 95\n[grid]\n\"support.kind\" = [\"rigid\", \"qzs\"]\n")
        .unwrap_err();
    assert!(e.to_string().contains("support.theta0_deg"), "{e}");
}

#[test]
fn missing_file_is_a_clear_error() {
    let e = Job::from_path(Path::new("/nonexistent/job.toml"), &[]).unwrap_err();
    assert!(
        matches!(&e, JobError::Io { path, .. } if path == "/nonexistent/job.toml"),
        "{e}"
    );
}

#[test]
fn canonical_text_round_trips_and_ignores_formatting() {
    let a = r#"
# a comment
[support]
theta0_deg = 30.0
beta_s = 0.9
[pedestrian]
speed_m_per_s = 1.2
[grid]
"support.kind" = ["linear", "qzs"]
"pedestrian.fp_hz" = { from = 1.5, to = 2.1, step = 0.3 }
"solver.modes" = [4, 6]
[optimize]
seed = 7
generations = 50
[optimize.bounds]
theta0_deg = [5, 60]
"#;
    let b = r#"
[grid]
"support.kind" = ["linear","qzs"]
"pedestrian.fp_hz" = [1.5, 1.8, 2.1]
"solver.modes" = { from = 4, to = 6, step = 2 }
[optimize]
bounds = { theta0_deg = [5, 60] }
generations = 50
seed = 7
[pedestrian]
speed_m_per_s = 1.20
[support.left]
beta_s = 0.9
theta0_deg = 30
[support.right]
theta0_deg = 30
beta_s = 0.9
[bridge]
length_m = 50
"#;
    let ja = parse(a).unwrap();
    let jb = parse(b).unwrap();
    assert_eq!(ja, jb);
    assert_eq!(ja.canonical_text(), jb.canonical_text());
    assert_eq!(ja.hash(), jb.hash());
    let again = parse(&ja.canonical_text()).unwrap();
    assert_eq!(again, ja);
    assert_eq!(again.canonical_text(), ja.canonical_text());
    assert_eq!(again.model, ja.model);
    // The declared order of grid axes matters.
    let c = a.replace("\"solver.modes\" = [4, 6]\n", "").replace(
        "\"support.kind\" = [\"linear\", \"qzs\"]\n",
        "\"support.kind\" = [\"linear\", \"qzs\"]\n\"solver.modes\" = [4, 6]\n",
    );
    let jc = parse(&c).unwrap();
    assert_ne!(jc.grid, ja.grid);
    assert_ne!(jc.hash(), ja.hash());
    // Any value change changes the hash.
    let jd = with_sets(a, &["bridge.damping_ratio=0.005"]).unwrap();
    assert_ne!(jd.hash(), ja.hash());
    let je = with_sets(a, &["optimize.seed=8"]).unwrap();
    assert_ne!(je.hash(), ja.hash());
    assert_eq!(je.optimize_table().unwrap()["seed"].as_integer(), Some(8));
}

#[test]
fn default_canonical_text_round_trips() {
    let d = Job::default_job();
    let text = d.canonical_text();
    assert!(
        text.contains("[support.left]") && text.contains("\"pedestrian.fp_hz\""),
        "{text}"
    );
    let again = parse(&text).unwrap();
    assert_eq!(again, d);
    assert_eq!(again.hash(), d.hash());
    assert_eq!(d.hash().len(), 64);
}

#[test]
fn optimize_section_is_kept_raw() {
    let job = with_sets(
        "[optimize]\nanything = { goes = true }\n",
        &["optimize.population=20", "optimize.nested.x=1"],
    )
    .unwrap();
    let t = job.optimize_table().unwrap();
    assert_eq!(t["anything"]["goes"].as_bool(), Some(true));
    assert_eq!(t["population"].as_integer(), Some(20));
    assert_eq!(t["nested"]["x"].as_integer(), Some(1));
    let empty = parse("[optimize]\n").unwrap();
    assert!(empty.optimize_table().is_none());
    assert_eq!(empty.hash(), parse("").unwrap().hash());
    let job = with_sets("", &["optimize.seed=3"]).unwrap();
    assert_eq!(job.optimize_table().unwrap()["seed"].as_integer(), Some(3));
}

#[test]
fn design_models_apply_grid_values() {
    let job = parse(
        r#"
[grid]
"support.theta0_deg" = [30.0, 45.0]
"pedestrian.fp_hz" = [1.5, 2.0, 2.5]
"support.k_h_n_per_m" = [4e5, 5e5]
"#,
    )
    .unwrap();
    assert_eq!(job.grid.design_count(), 4);
    assert_eq!(job.grid.run_count(), 12);
    let m = job.design_model(1).unwrap();
    assert_eq!(m.left.theta0_rad, 30f64.to_radians());
    assert_eq!(m.right.k_h, HorizontalStiffness::Value(5e5));
    assert_eq!(m.pedestrian.fp_hz, 2.0, "f_p untouched");
    let m = job.design_model(2).unwrap();
    assert_eq!(m.left.theta0_rad, 45f64.to_radians());
    assert_eq!(m.left.k_h, HorizontalStiffness::Value(4e5));
    assert_eq!(job.grid.fp_values(2.0), vec![1.5, 2.0, 2.5]);
}

#[test]
fn model_with_applies_values_as_one_layer() {
    let job = Job::default_job();
    let m = job
        .model_with(&[
            ("support.k_h_n_per_m".into(), AxisValue::Number(6e5)),
            ("support.theta0_deg".into(), AxisValue::Number(20.0)),
            ("pedestrian.fp_hz".into(), AxisValue::Number(2.4)),
            ("support.kind".into(), AxisValue::Text("qzs".into())),
        ])
        .unwrap();
    assert_eq!(m.left.k_h, HorizontalStiffness::Value(6e5));
    assert_eq!(m.left.theta0_rad, 20f64.to_radians());
    assert_eq!(m.pedestrian.fp_hz, 2.4);
    // One-end values are applied after shared ones whatever their order.
    let m = job
        .model_with(&[
            ("support.left.theta0_deg".into(), AxisValue::Number(10.0)),
            ("support.theta0_deg".into(), AxisValue::Number(20.0)),
        ])
        .unwrap();
    assert_eq!(m.left.theta0_rad, 10f64.to_radians());
    assert_eq!(m.right.theta0_rad, 20f64.to_radians());
    let e = job
        .model_with(&[("support.theta0_deg".into(), AxisValue::Number(95.0))])
        .unwrap_err();
    assert!(e.to_string().contains("support.theta0_deg"));
    let e = job
        .model_with(&[
            ("support.k_h_n_per_m".into(), AxisValue::Number(6e5)),
            ("support.beta_s".into(), AxisValue::Number(0.9)),
        ])
        .unwrap_err();
    assert!(matches!(e, JobError::Conflict { .. }));
    let e = job
        .model_with(&[("support.thet0_deg".into(), AxisValue::Number(9.0))])
        .unwrap_err();
    assert!(e.to_string().contains("did you mean support.theta0_deg"));
}

#[test]
fn grid_axis_values_are_checked_before_anything_runs() {
    let e =
        parse("[grid]\n\"support.theta0_deg\" = { from = 50, to = 95, step = 5 }\n").unwrap_err();
    let t = e.to_string();
    assert!(t.contains("support.theta0_deg") && t.contains("90"), "{t}");
    let e = parse("[grid]\n\"support.beta_s\" = []\n").unwrap_err();
    assert!(matches!(e, JobError::EmptyAxis { .. }));
    // A grid axis replaces the file's alternative.
    let job = parse("[support]\nk_h_n_per_m = 4e5\n[grid]\n\"support.beta_s\" = [0.8]\n").unwrap();
    assert_eq!(
        job.design_model(0).unwrap().left.k_h,
        HorizontalStiffness::BetaS(0.8)
    );
}

#[test]
fn a_set_that_every_design_replaces_is_named_with_the_key_that_replaces_it() {
    let replaced = |sets: &[&str], varied: &[&str]| {
        let job = with_sets("", sets).unwrap();
        job.set_replaced_by(varied.iter().copied())
            .map(|(arg, key)| (arg.to_string(), key))
    };
    let hit = |arg: &str, key: &str| Some((arg.to_string(), key.to_string()));
    let axis = ["support.theta0_deg", "pedestrian.fp_hz"];
    // The same key, and one end of a key varied on both.
    assert_eq!(
        replaced(&["support.theta0_deg=30"], &axis),
        hit("support.theta0_deg=30", "support.theta0_deg")
    );
    assert_eq!(
        replaced(&["support.left.theta0_deg=30"], &axis),
        hit("support.left.theta0_deg=30", "support.theta0_deg")
    );
    assert_eq!(
        replaced(&["solver.modes=4", "pedestrian.fp_hz=2.0"], &axis),
        hit("pedestrian.fp_hz=2.0", "pedestrian.fp_hz")
    );
    // Both ends set, both varied one by one: replaced; only one varied: the other end
    // keeps the override, which then changes results.
    let ends = ["support.left.beta_s", "support.right.beta_s"];
    assert_eq!(
        replaced(&["support.beta_s=0.9"], &ends),
        hit("support.beta_s=0.9", "support.left.beta_s")
    );
    assert_eq!(replaced(&["support.beta_s=0.9"], &ends[..1]), None);
    // An alternative is replaced too (a β_s axis sets k_h through β_s).
    assert_eq!(
        replaced(&["support.right.k_h_n_per_m=4e5"], &["support.beta_s"]),
        hit("support.right.k_h_n_per_m=4e5", "support.beta_s")
    );
    assert_eq!(
        replaced(
            &["pedestrian.speed_m_per_s=1.4"],
            &["pedestrian.step_length_m"]
        ),
        hit("pedestrian.speed_m_per_s=1.4", "pedestrian.step_length_m")
    );
    // Keys no design replaces, and the file's own values, are not named.
    assert_eq!(
        replaced(&["support.bars=4", "solver.rtol=1e-5"], &axis),
        None
    );
    let job = parse("[support]\ntheta0_deg = 30\n").unwrap();
    assert_eq!(job.set_replaced_by(axis), None);
}

/// Canonical text round trip over many generated jobs with awkward floats
/// (a small deterministic generator instead of a property-test framework).
#[test]
fn canonical_round_trip_on_generated_jobs() {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for _ in 0..300 {
        let mut u = || (next() >> 11) as f64 / (1u64 << 53) as f64;
        let theta = 1e-3 + u() * 89.99;
        let beta = u() * 1.5;
        let length = 10.0 + u() * 90.0;
        let fp = 0.1 + 0.2 + u() * 3.0;
        let lambda = u() * 1e5;
        let alt_speed = u() < 0.5;
        let alt_kh = u() < 0.5;
        let kind = ["rigid", "linear", "qzs"][(u() * 3.0) as usize];
        let n = 1 + (u() * 4.0) as usize;
        let axis: Vec<String> = (0..n)
            .map(|i| format!("{:?}", 0.7 + 0.01 * i as f64 + u() * 1e-9))
            .collect();
        let text = format!(
            "[bridge]\nlength_m = {length:?}\n[pedestrian]\nfp_hz = {fp:?}\n{}\n\
             [support]\nkind = \"{kind}\"\ntheta0_deg = {theta:?}\n{}\nlambda_n_s_per_m = {lambda:?}\n\
             [support.right]\ntheta0_deg = {:?}\n\
             [grid]\n\"support.lambda_n_s_per_m\" = {{ from = 0.0, to = {lambda:?}, count = 3 }}\n\"pedestrian.fp_hz\" = [{}]\n",
            if alt_speed { format!("speed_m_per_s = {:?}", 0.5 + u()) } else { format!("step_length_m = {:?}", 0.5 + u()) },
            if alt_kh { format!("k_h_n_per_m = {:?}", u() * 1e6) } else { format!("beta_s = {beta:?}") },
            theta * 0.5,
            axis.join(", "),
        );
        let job = parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let canon = job.canonical_text();
        let again = parse(&canon).unwrap_or_else(|e| panic!("{e}\n{canon}"));
        assert_eq!(again, job, "{text}\n{canon}");
        assert_eq!(again.model, job.model);
        assert_eq!(again.canonical_text(), canon);
    }
}

/// Jobs without `[crowd]` keep the hashes they had without the crowd check, also with the
/// default width spelled out. (Pinned from engine 0.6 with `solver.rtol` = 1e-6; the
/// engine of a1a0581, default 1e-7, gave 66000b07….)
#[test]
fn jobs_without_crowd_keep_their_hashes() {
    let empty = "ff64a12b163b629cfc964cef3904ed495e25c6d5fab0613b1ff5cd2b641785fa";
    assert_eq!(parse("").unwrap().hash(), empty);
    assert_eq!(parse("[bridge]\nwidth_m = 2.5\n").unwrap().hash(), empty);
    assert!(!parse("").unwrap().canonical_text().contains("width_m"));
    // A width that is not the default, or a crowd, is a different job.
    assert_ne!(parse("[bridge]\nwidth_m = 3.0\n").unwrap().hash(), empty);
    let d = Job::default_job();
    assert_ne!(d.hash(), empty);
    let text = d.canonical_text();
    assert!(
        text.contains("[crowd]") && text.contains("width_m = 2.5"),
        "{text}"
    );
    assert_eq!(parse(&text).unwrap(), d);
    assert_eq!(parse(&text).unwrap().hash(), d.hash());
}

#[test]
fn crowd_keys_parse_replace_and_validate() {
    use qzs_solver::crowd::{CrowdDensity, TrafficClass};
    let j =
        parse("[bridge]\nwidth_m = 3.0\n[crowd]\ndensity_p_per_m2 = 0.3\nmass_kg = 80\n").unwrap();
    let c = j.crowd.clone().unwrap();
    assert_eq!(c.density, CrowdDensity::PerM2(0.3));
    assert_eq!((c.mass_kg, c.duration_s, c.width_m), (80.0, 200.0, 3.0));
    // --set of the alternative replaces the file's.
    let j = with_sets(
        "[crowd]\ndensity_p_per_m2 = 0.3\n",
        &["crowd.traffic_class=TC4"],
    )
    .unwrap();
    assert_eq!(
        j.crowd.unwrap().density,
        CrowdDensity::Class(TrafficClass::Tc4)
    );
    // Both in one layer: an error naming both keys.
    let e = parse("[crowd]\ntraffic_class = \"TC2\"\ndensity_p_per_m2 = 0.2\n").unwrap_err();
    assert!(matches!(e, JobError::Conflict { .. }), "{e}");
    for (text, key) in [
        ("[crowd]\ntraffic_class = \"TC6\"\n", "crowd.traffic_class"),
        (
            "[crowd]\ndensity_p_per_m2 = -1.0\n",
            "crowd.density_p_per_m2",
        ),
        (
            "[crowd]\ndensity_p_per_m2 = 0.0\n",
            "crowd.density_p_per_m2",
        ),
        ("[crowd]\nduration_s = 0.0\n", "crowd.duration_s"),
        ("[crowd]\nmass_kg = -70.0\n", "crowd.mass_kg"),
        ("[bridge]\nwidth_m = 0.0\n", "bridge.width_m"),
        ("[bridge]\nwidth_m = -1.0\n[crowd]\n", "bridge.width_m"),
        ("[crowd]\nwidth_m = 2.0\n", "crowd.width_m"),
    ] {
        let e = parse(text).unwrap_err().to_string();
        assert!(e.contains(key), "{text}: {e}");
    }
    let e = parse("[crowd]\ntraffic_class = \"TC6\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("TC1") && e.contains("TC5"), "{e}");
}

#[test]
fn the_traffic_class_can_be_a_grid_axis() {
    let j = parse(
        "[grid]\n\"crowd.traffic_class\" = [\"TC1\", \"TC3\"]\n\"support.beta_s\" = [0.8, 0.9]\n",
    )
    .unwrap();
    assert!(j.crowd.is_none() && j.has_crowd());
    assert_eq!(j.grid.design_count(), 4);
    let c = j.design_crowd(2).unwrap().unwrap();
    assert_eq!(
        c.traffic_class(),
        Some(qzs_solver::crowd::TrafficClass::Tc3)
    );
    let again = parse(&j.canonical_text()).unwrap();
    assert_eq!(again.hash(), j.hash());
    let e = parse("[grid]\n\"crowd.traffic_class\" = [\"TC7\"]\n").unwrap_err();
    assert!(e.to_string().contains("crowd.traffic_class"), "{e}");
    // A class axis over a density base: the axis replaces it per design.
    let j = parse("[crowd]\ndensity_p_per_m2 = 0.4\n[grid]\n\"crowd.traffic_class\" = [\"TC2\"]\n")
        .unwrap();
    assert_eq!(
        j.design_crowd(0).unwrap().unwrap().density_p_per_m2(50.0),
        0.2
    );
}

#[test]
fn reduce_pareto_is_checked_and_part_of_the_hash() {
    let plain = parse("").unwrap();
    assert!(plain.reduce_pareto().is_empty());
    assert!(!plain.canonical_text().contains("[reduce]"));
    let j = parse("[reduce]\npareto = [\"worst_max_defl_m\", \"worst_max_acc_m_s2\"]\n").unwrap();
    assert_eq!(
        j.reduce_pareto(),
        ["worst_max_defl_m", "worst_max_acc_m_s2"]
    );
    assert_ne!(j.hash(), plain.hash());
    let back = parse(&j.canonical_text()).unwrap();
    assert_eq!(back, j);
    let set = with_sets("", &["reduce.pareto=[\"worst_max_stroke_m\"]"]).unwrap();
    assert_eq!(set.reduce_pareto(), ["worst_max_stroke_m"]);
    for bad in [
        "[reduce]\npareto = [\"speed\"]\n",
        "[reduce]\npareto = [\"worst_max_defl_m\", \"worst_max_defl_m\"]\n",
        "[reduce]\npareto = \"worst_max_defl_m\"\n",
    ] {
        match parse(bad) {
            Err(JobError::Invalid { key, .. }) => assert_eq!(key, "reduce.pareto", "{bad}"),
            other => panic!("{bad}: {other:?}"),
        }
    }
    assert!(matches!(
        parse("[reduce]\nflags = 1\n"),
        Err(JobError::UnknownKey { .. })
    ));
}

#[test]
fn an_empty_crowd_section_turns_the_check_on_with_the_defaults() {
    let job = parse("[crowd]\n").unwrap();
    assert_eq!(job.crowd, Some(qzs_solver::crowd::Crowd::default()));
    assert!(job.has_crowd());
    assert_ne!(job.hash(), parse("").unwrap().hash());
    // The same job as the default one, which names TC2 (the default class).
    assert_eq!(job.hash(), Job::default_job().hash());
}

#[test]
fn ignored_support_keys_must_still_be_finite() {
    for set in [
        "support.theta0_deg=nan",
        "support.lambda_n_s_per_m=inf",
        "support.beta_s=-inf",
    ] {
        let e = err("[support]\nkind = \"rigid\"\n", &[set]);
        assert!(e.contains("a finite number"), "{set}: {e}");
    }
}

#[test]
fn counts_out_of_range_say_the_range_of_their_key() {
    let e = err("", &["support.bars=-1"]);
    assert!(e.contains("support.bars = -1") && e.contains("≥ 1"), "{e}");
    let e = err("", &["support.bars=0"]);
    assert!(e.contains("≥ 1"), "{e}");
    let e = err("", &["pedestrian.harmonics=5000000000"]);
    assert!(e.contains("0 to 4"), "{e}");
}

#[test]
fn a_section_given_where_a_key_belongs_is_not_suggested_as_itself() {
    let e = err("", &["support.left=1"]);
    assert!(!e.contains("did you mean support.left?"), "{e}");
    assert!(
        e.contains("a key of [support.left], such as support.left."),
        "{e}"
    );
    // An unquoted dotted grid key: TOML reads it as a table named by the section.
    let e = err("[grid]\nsupport.theta0_deg = [30, 45]\n", &[]);
    assert!(
        e.contains("quoted dotted key") && !e.contains("did you mean support?"),
        "{e}"
    );
}

#[test]
fn grid_ranges_and_lists_that_repeat_or_drop_a_value_are_refused() {
    for (axis, want) in [
        ("[30, 30.0]", "given twice"),
        ("[\"qzs\", \"qzs\"]", "given twice"),
        ("{ from = 0.8, to = 0.8, count = 3 }", "given twice"),
        ("{ from = 30, to = 50, count = 1 }", "count ≥ 2"),
        ("{ from = 60, to = 5, step = 2.5 }", "negative step"),
        ("{ from = 5, to = 60, count = 0 }", "count 0"),
    ] {
        let key = if axis.contains("qzs") {
            "support.kind"
        } else {
            "support.theta0_deg"
        };
        let e = err(&format!("[grid]\n\"{key}\" = {axis}\n"), &[]);
        assert!(e.contains(key) && e.contains(want), "{axis}: {e}");
    }
    // One value from = to is one value.
    let job =
        parse("[grid]\n\"support.theta0_deg\" = { from = 40, to = 40, count = 1 }\n").unwrap();
    assert_eq!(job.grid.axes[0].values, vec![AxisValue::Number(40.0)]);
}

#[test]
fn an_empty_pareto_list_is_refused() {
    let e = err("[reduce]\npareto = []\n", &[]);
    assert!(e.contains("reduce.pareto") && e.contains("1 to"), "{e}");
    let e = err("", &["reduce.pareto=[]"]);
    assert!(e.contains("reduce.pareto"), "{e}");
}

#[test]
fn only_numeric_range_keys_are_continuous() {
    assert_eq!(is_continuous_key("support.theta0_deg"), Some(true));
    assert_eq!(is_continuous_key("support.left.k_v_n_per_m"), Some(true));
    for k in [
        "support.bars",
        "solver.modes",
        "pedestrian.harmonics",
        "support.kind",
        "pedestrian.load_model",
        "crowd.traffic_class",
        "pedestrian.phases_rad",
    ] {
        assert_eq!(is_continuous_key(k), Some(false), "{k}");
    }
    assert_eq!(is_continuous_key("support.nope"), None);
}

#[test]
fn set_takes_quoted_parts_of_optimize_keys_as_the_file_does() {
    let file = parse("[optimize.variables]\n\"support.theta0_deg\" = [5, 60]\n").unwrap();
    let set = with_sets("", &["optimize.variables.\"support.theta0_deg\"=[5, 60]"]).unwrap();
    assert_eq!(file.optimize_table(), set.optimize_table());
    let e = err("", &["optimize..x=1"]);
    assert!(e.contains("optimize..x"), "{e}");
}

#[test]
fn the_model_defaults_are_the_empty_jobs_model_without_grid_or_crowd() {
    let text = Job::model_defaults_text();
    let t: toml::Table = text.parse().unwrap();
    for s in ["bridge", "pedestrian", "support", "solver"] {
        assert!(t.contains_key(s), "{s} missing: {text}");
    }
    for s in ["grid", "crowd", "optimize", "reduce"] {
        assert!(!t.contains_key(s), "{s} is not a model default: {text}");
    }
    // It is a job: parsed, the same model as the empty job.
    assert_eq!(parse(&text).unwrap().model, parse("").unwrap().model);
}
