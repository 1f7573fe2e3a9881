// Temporary experiment: where in time the coarse-step error develops.
use qzs_solver::test_models::qzs_beta;
use qzs_solver::*;
fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let (beta, th, lam, fp, steps, harm, modes) = (args[0], args[1], args[2], args[3], args[4] as usize, args[5] as u32, args[6] as usize);
    let mut m = if beta < 0.0 { qzs_solver::test_models::rigid() } else { qzs_beta(beta, th, lam) };
    if args.len() > 7 { m.pedestrian.load_model = LoadModel::Force; }
    m.pedestrian.fp_hz = fp;
    m.pedestrian.harmonics = harm;
    m.pedestrian.phases_rad = vec![0.0; harm as usize];
    m.solver.modes = modes;
    m.solver.rtol = rtol_for_steps_per_period(steps);
    let d = Design::new(&m).unwrap();
    if std::env::var("QZS_TRACE").is_ok() {
        let l = d.run(&m.pedestrian);
        println!("lockstep {:.17e}", l.responses.max_defl_m);
    } else {
        let h = 1.0 / fp / steps as f64;
        let (r, hist) = d.run_with_history(&m.pedestrian, h);
        println!("reference {:.17e}", r.responses.max_defl_m);
        for (t, w) in hist.t_s.iter().zip(&hist.w_mid_m) {
            println!("RF {:.17e} {:.17e}", t, w);
        }
    }
}
