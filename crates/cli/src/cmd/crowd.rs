//! `qzs crowd`: the crowd check of one design (docs/model.md §4b, HiVoSS/Sétra).
//!
//! JSON output: the crowd (`traffic_class`, `density_p_per_m2`, `n_pedestrians`,
//! `n_equivalent_per_m2`), the statics of the crowd-loaded deck with the fields of
//! `modes --json` (`k_lin_left_n_per_m`, `z_s_left_m`, …; `status` is the loaded design's
//! static status), `crowd_design_status`, `modes` (one object per mode of the loaded deck),
//! the governing peak (`crowd_max_acc_m_s2`, `crowd_mode`, `crowd_f_hz`, `crowd_at_x_m`) and
//! `comfort_class`. Non-finite numbers are `null`.

use super::modes::{num, show, statics_json, stroke, EndsTable};
use qzs_solver::crowd::{crowd_check, CrowdResult};
use serde_json::{Map, Value};

/// The long help of `qzs crowd` (attached to its subcommand in main.rs).
pub const LONG_ABOUT: &str = "The crowd check of one design (docs/model.md §4b; HiVoSS 2008, Sétra 2006).\n\n\
The crowd of the job's [crowd] section (traffic_class \"TC1\"…\"TC5\" or density_p_per_m2, \
mass_kg, duration_s; TC2 when the job has none) stands on the deck of width bridge.width_m: \
its mass is added to the deck and its weight to the supports, which stay the ones built for \
the self-weight, so a QZS support is reported stiffened, without equilibrium or beyond its \
stroke. Each mode of the loaded deck with ψ(f) > 0 gets the equivalent harmonic load \
P·n′·B·ψ·cos(2πf·t)·sign(φ(x)) for duration_s on the full nonlinear model; the peak |w_tt| \
over time and the deck points x = 0, L/20, …, L is reported per mode, the largest governs, \
and its comfort class (CL1 < 0.5, CL2 < 1.0, CL3 ≤ 2.5 m/s², CL4 above) is given.\n\n\
Example:\n  qzs crowd --set crowd.traffic_class=TC3 --json\n  qzs crowd jobs/default.toml --set support.beta_s=0.9";

/// Arguments of `qzs crowd`: those of `qzs modes`.
pub use super::modes::Args;

/// Runs `qzs crowd`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let job = args.job.load()?;
    let crowd = job.crowd_or_default();
    let r = crowd_check(&job.model, &crowd)?;
    if args.json {
        let mut o = crowd_json(&r);
        o.insert("job_hash".into(), Value::String(job.hash()));
        println!("{}", Value::Object(o));
    } else {
        print!("{}", crowd_text(&r));
    }
    Ok(())
}

/// The crowd check as flat JSON fields.
pub(crate) fn crowd_json(r: &CrowdResult) -> Map<String, Value> {
    let mut o = Map::new();
    o.insert(
        "traffic_class".into(),
        r.traffic_class
            .map_or(Value::Null, |c| Value::String(c.name().into())),
    );
    o.insert("density_p_per_m2".into(), num(r.density_p_per_m2));
    o.insert("n_pedestrians".into(), num(r.n_pedestrians));
    o.insert("n_equivalent_per_m2".into(), num(r.n_equivalent_per_m2));
    o.insert(
        "loaded_mass_per_length_kg_per_m".into(),
        num(r.loaded_mass_per_length_kg_per_m),
    );
    o.insert(
        "crowd_design_status".into(),
        Value::String(r.status.name().into()),
    );
    for (k, v) in statics_json(&r.statics) {
        if k != "modes" {
            o.insert(k, v);
        }
    }
    o.insert("z_s_unloaded_left_m".into(), num(r.unloaded_z_s_m[0]));
    o.insert("z_s_unloaded_right_m".into(), num(r.unloaded_z_s_m[1]));
    o.insert(
        "modes".into(),
        Value::Array(
            r.modes
                .iter()
                .map(|m| {
                    let mut e = Map::new();
                    e.insert("mode".into(), Value::from(m.mode));
                    e.insert("f_hz".into(), num(m.f_hz));
                    e.insert("psi".into(), num(m.psi));
                    e.insert("loaded".into(), Value::Bool(m.loaded));
                    e.insert("max_acc_m_s2".into(), num(m.max_acc_m_s2));
                    e.insert("at_x_m".into(), num(m.at_x_m));
                    Value::Object(e)
                })
                .collect(),
        ),
    );
    o.insert("crowd_max_acc_m_s2".into(), num(r.max_acc_m_s2));
    o.insert("crowd_mode".into(), r.mode.map_or(Value::Null, Value::from));
    o.insert("crowd_f_hz".into(), num(r.f_hz));
    o.insert("crowd_at_x_m".into(), num(r.at_x_m));
    o.insert(
        "comfort_class".into(),
        r.comfort_class()
            .map_or(Value::Null, |c| Value::String(c.into())),
    );
    o.insert(
        "error".into(),
        r.error.clone().map_or(Value::Null, Value::String),
    );
    o
}

/// The crowd check as a short table with units.
pub(crate) fn crowd_text(r: &CrowdResult) -> String {
    let mut out = String::new();
    let class = r.traffic_class.map_or("-", |c| c.name());
    out.push_str(&format!(
        "crowd: traffic class {class}, d = {} pedestrians/m², n = {}, n' = {} per m², m' = {} kg/m\n",
        show(r.density_p_per_m2, 1.0, 4),
        show(r.n_pedestrians, 1.0, 1),
        show(r.n_equivalent_per_m2, 1.0, 5),
        show(r.loaded_mass_per_length_kg_per_m, 1.0, 1),
    ));
    out.push_str(&format!("crowd design status: {}\n", r.status));
    let mut t = EndsTable::new(&mut out, "support under the crowd", &r.statics);
    t.row("static load S, kN", |_, s| show(s.static_load_n, 1e-3, 3));
    t.row("z_s unloaded -> loaded, mm", |i, s| {
        format!(
            "{} -> {}",
            show(r.unloaded_z_s_m[i], 1e3, 1),
            show(s.z_s_m, 1e3, 1)
        )
    });
    t.row("k_lin loaded, kN/m", |_, s| show(s.k_lin_n_per_m, 1e-3, 3));
    t.row("stroke down / up, mm", |_, s| stroke(s));
    if !r.modes.is_empty() {
        out.push_str(&format!(
            "{:>4} {:>10} {:>7} {:>7} {:>14} {:>8}\n",
            "mode", "f, Hz", "psi", "loaded", "max acc, m/s²", "at x, m"
        ));
        for m in &r.modes {
            out.push_str(&format!(
                "{:>4} {:>10} {:>7} {:>7} {:>14} {:>8}\n",
                m.mode,
                show(m.f_hz, 1.0, 4),
                show(m.psi, 1.0, 3),
                if m.loaded { "yes" } else { "no" },
                show(m.max_acc_m_s2, 1.0, 4),
                show(m.at_x_m, 1.0, 1)
            ));
        }
    }
    match r.mode {
        Some(j) => out.push_str(&format!(
            "governing: mode {j} at {} Hz, peak {} m/s² at x = {} m, comfort class {}\n",
            show(r.f_hz, 1.0, 4),
            show(r.max_acc_m_s2, 1.0, 4),
            show(r.at_x_m, 1.0, 1),
            r.comfort_class().unwrap_or("-")
        )),
        None => out.push_str(&format!(
            "governing: none (no mode loaded or not integrated), peak {} m/s², comfort class {}\n",
            show(r.max_acc_m_s2, 1.0, 4),
            r.comfort_class().unwrap_or("-")
        )),
    }
    if let Some(e) = &r.error {
        out.push_str(&format!("note: {e}\n"));
    }
    out
}
