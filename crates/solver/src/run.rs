//! Turns integrator step points into responses, stop conditions and an optional
//! sampled time history; shared by every integrator.

use crate::acc::PointPieces;
use crate::dynamics::System;
use crate::load::PedestrianLoad;
use crate::results::{History, Responses, Status};
use crate::track::{Sample, Tracker};

/// The state at one time point as an integrator reports it.
pub(crate) struct StepPoint<'a> {
    pub t: f64,
    pub q: &'a [f64],
    pub dq: &'a [f64],
    /// q̈ (left limit at a breakpoint).
    pub acc: &'a [f64],
    /// G(t), N.
    pub load_n: f64,
}

/// The end of one integration.
#[derive(Debug, Clone)]
pub(crate) struct Outcome {
    pub status: Status,
    pub responses: Responses,
    pub error: Option<String>,
}

/// Collects responses (and optionally a history) from step points.
pub(crate) struct Recorder<'a> {
    sys: &'a System,
    load: &'a PedestrianLoad,
    tracker: Tracker,
    stop: Option<(Status, String)>,
    hist: Option<(f64, History)>,
    last: Option<[f64; 8]>,
    /// The (t, a) of up to two points before `last`, oldest first, for the history's
    /// acceleration (none at the start and after a restart of its interpolation).
    before_last: Vec<(f64, f64)>,
    runaway_m: f64,
    /// The mid-span acceleration's points, turned into pieces for the tracker.
    acc_pieces: PointPieces,
}

impl<'a> Recorder<'a> {
    pub fn new(sys: &'a System, load: &'a PedestrianLoad, history_dt: Option<f64>) -> Recorder<'a> {
        Recorder {
            sys,
            load,
            tracker: Tracker::new(load.t_cross_s).with_laws(&sys.ends),
            stop: None,
            hist: history_dt.map(|dt| (dt, History::default())),
            last: None,
            before_last: Vec::new(),
            runaway_m: 10.0 * sys.length_m,
            acc_pieces: PointPieces::default(),
        }
    }

    /// Records one point; sets the stop status if a limit is crossed.
    pub fn push(&mut self, p: &StepPoint) {
        let sys = self.sys;
        let dot = System::dot;
        let w = [
            dot(&sys.phi_mid, p.q),
            dot(&sys.phi_mid, p.dq),
            dot(&sys.phi_mid, p.acc),
        ];
        let mut u = [[0.0; 3]; 2];
        let mut force = [[0.0; 2]; 2];
        for (e, end) in sys.ends.iter().enumerate() {
            if end.active {
                u[e] = [
                    dot(&end.phi, p.q),
                    dot(&end.phi, p.dq),
                    dot(&end.phi, p.acc),
                ];
                force[e] = [end.force(u[e][0], u[e][1]), end.force_rate(&u[e])];
            }
        }
        let flex = [
            w[0] - 0.5 * (u[0][0] + u[1][0]),
            w[1] - 0.5 * (u[0][1] + u[1][1]),
            w[2] - 0.5 * (u[0][2] + u[1][2]),
        ];
        let finite = w.iter().chain(flex.iter()).all(|v| v.is_finite())
            && force.iter().all(|v| v[0].is_finite());
        if !finite || w[0].abs() > self.runaway_m {
            self.stop = Some((
                Status::Diverged,
                format!("non-finite or runaway state at t = {:.6} s", p.t),
            ));
            return;
        }
        for (e, end) in sys.ends.iter().enumerate() {
            if end.exceeded(u[e][0]) {
                let side = if e == 0 { "left" } else { "right" };
                let limit = if u[e][0] > 0.0 {
                    end.stroke_down
                } else {
                    end.stroke_up
                };
                self.stop = Some((
                    Status::StrokeExceeded,
                    format!(
                        "{side} support travel {:.6} m reached its stroke limit {:.6} m at t = {:.6} s",
                        u[e][0], limit, p.t
                    ),
                ));
            }
        }
        self.acc_pieces.push(p.t, w[2], &mut self.tracker.acc);
        self.tracker.push(Sample {
            t_s: p.t,
            w,
            flex,
            u,
            force,
        });
        let cur = [p.t, w[0], w[1], w[2], u[0][0], u[0][1], u[1][0], u[1][1]];
        if let Some((dt, h)) = &mut self.hist {
            let dt = *dt;
            let x_of = |t: f64| (self.load.position_m(t)).min(sys.length_m);
            match self.last {
                None => {
                    push_hist(h, &cur, x_of(p.t), p.load_n);
                }
                Some(prev) => {
                    let mut k = (h.t_s.len()) as f64;
                    while k * dt <= cur[0] + 1e-12 {
                        let ts = k * dt;
                        let th = ((ts - prev[0]) / (cur[0] - prev[0])).clamp(0.0, 1.0);
                        let span = cur[0] - prev[0];
                        let herm = |a: f64, da: f64, b: f64, db: f64| {
                            let t2 = th * th;
                            let t3 = t2 * th;
                            (2.0 * t3 - 3.0 * t2 + 1.0) * a
                                + (t3 - 2.0 * t2 + th) * span * da
                                + (-2.0 * t3 + 3.0 * t2) * b
                                + (t3 - t2) * span * db
                        };
                        // The acceleration has no derivative at the points: the cubic
                        // through this interval's ends and the two points before (fewer
                        // at the start of a stream). A line alone put the history's peak
                        // acceleration 2.8e-4 below the response on the default run.
                        let mut nodes = self.before_last.clone();
                        nodes.push((prev[0], prev[3]));
                        nodes.push((cur[0], cur[3]));
                        let acc = crate::acc::lagrange(&nodes, ts);
                        let row = [
                            ts,
                            herm(prev[1], prev[2], cur[1], cur[2]),
                            0.0,
                            acc,
                            herm(prev[4], prev[5], cur[4], cur[5]),
                            0.0,
                            herm(prev[6], prev[7], cur[6], cur[7]),
                            0.0,
                        ];
                        let g = if self.load.on_bridge(ts) {
                            self.load.force_n(ts)
                        } else {
                            0.0
                        };
                        push_hist(h, &row, x_of(ts), g);
                        k += 1.0;
                    }
                }
            }
        }
        if self.hist.is_some() {
            match self.last {
                Some(l) if l[0] < cur[0] => {
                    if self.before_last.len() == 2 {
                        self.before_last.remove(0);
                    }
                    self.before_last.push((l[0], l[3]));
                }
                _ => self.before_last.clear(),
            }
        }
        self.last = Some(cur);
    }

    /// Restarts the acceleration's interpolation at a breakpoint of the forcing, where
    /// q̈ jumps: `acc` is its right limit at the time of the last point.
    pub fn restart_acc(&mut self, t: f64, acc: &[f64]) {
        let a = System::dot(&self.sys.phi_mid, acc);
        self.acc_pieces.push(t, a, &mut self.tracker.acc);
        // The history's next interval starts from the right limit too.
        if let Some(last) = self.last.as_mut().filter(|l| l[0] == t) {
            last[3] = a;
            self.before_last.clear();
        }
    }

    /// The stop status, if a limit was crossed.
    pub fn stop(&self) -> Option<Status> {
        self.stop.as_ref().map(|s| s.0)
    }

    /// Finishes the run with the integrator's status (a recorded stop takes precedence).
    pub fn finish(mut self, status: Status) -> (Outcome, Option<History>) {
        self.acc_pieces.flush(&mut self.tracker.acc);
        let (status, error) = match self.stop {
            Some((s, msg)) => (s, Some(msg)),
            None if status == Status::Ok => (Status::Ok, None),
            None => (
                status,
                Some("the integrator failed to converge".to_string()),
            ),
        };
        let responses = self.tracker.responses();
        (
            Outcome {
                status,
                responses,
                error,
            },
            self.hist.map(|h| h.1),
        )
    }
}

fn push_hist(h: &mut History, row: &[f64; 8], x: f64, load_n: f64) {
    h.t_s.push(row[0]);
    h.w_mid_m.push(row[1]);
    h.acc_mid_m_s2.push(row[3]);
    h.u_left_m.push(row[4]);
    h.u_right_m.push(row[6]);
    h.x_p_m.push(x);
    h.load_n.push(load_n);
}
