//! The local stage: from the graph's track, a polyline of a few waypoints and a speed schedule
//! of a few time blocks, improved by pattern search with every candidate sailed in the
//! environment's own dynamics ([`super::sail`]) and costed with its own fuel model.
//!
//! A candidate is the waypoints' offsets square to the initial track and a speed per block
//! ("shape"); the speed of every step is its block's shape plus one offset δ, solved for each
//! candidate so that the ship enters the arrival circle at the target time. Fuel, not an
//! estimate of it, is what the search compares, so slowing where the current carries the ship,
//! or timing a passage to a current that turns, are found where they pay.

use super::sail::{sail_costed, Follower, Sailed};
use super::Objective;
use crate::env::World;
use crate::safety::local_nm;
use seaway_core::geo::LatLon;
use std::sync::atomic::{AtomicU64, Ordering};

fn leg_clear(world: &World, a: LatLon, b: LatLon, clear_nm: f64) -> bool {
    crate::route::leg_clear(&world.mask, a, b, clear_nm)
}

/// Douglas–Peucker on the track, keeping a point wherever dropping it would move the track by
/// more than `tol_nm` or put a leg near land; then legs longer than `max_leg_nm` are split
/// evenly, so the search has turning points to bend the track with.
pub fn simplify(
    world: &World,
    pts: &[LatLon],
    tol_nm: f64,
    clear_nm: f64,
    max_leg_nm: f64,
) -> Vec<LatLon> {
    fn rec(
        world: &World,
        pts: &[LatLon],
        tol: f64,
        clear: f64,
        lo: usize,
        hi: usize,
        keep: &mut Vec<bool>,
    ) {
        if hi <= lo + 1 {
            return;
        }
        let (bx, by) = local_nm(pts[lo], pts[hi]);
        let len = bx.hypot(by).max(1e-9);
        let mut far = (0.0, lo + 1);
        for (i, p) in pts.iter().enumerate().take(hi).skip(lo + 1) {
            let (px, py) = local_nm(pts[lo], *p);
            let d = (px * by - py * bx).abs() / len;
            if d > far.0 {
                far = (d, i);
            }
        }
        if far.0 > tol || !leg_clear(world, pts[lo], pts[hi], clear) {
            keep[far.1] = true;
            rec(world, pts, tol, clear, lo, far.1, keep);
            rec(world, pts, tol, clear, far.1, hi, keep);
        }
    }
    if pts.len() <= 2 {
        return pts.to_vec();
    }
    let mut keep = vec![false; pts.len()];
    keep[0] = true;
    keep[pts.len() - 1] = true;
    rec(world, pts, tol_nm, clear_nm, 0, pts.len() - 1, &mut keep);
    let kept: Vec<LatLon> = pts
        .iter()
        .zip(&keep)
        .filter(|(_, &k)| k)
        .map(|(p, _)| *p)
        .collect();
    let mut out = vec![kept[0]];
    for w in kept.windows(2) {
        let n = (w[0].distance_nm(w[1]) / max_leg_nm).ceil().max(1.0) as usize;
        for i in 1..=n {
            out.push(w[0].interpolate(w[1], i as f64 / n as f64));
        }
    }
    out
}

/// A candidate's score.
#[derive(Debug, Clone, Copy)]
pub struct Scored {
    /// Fuel (t) for the fuel objective, hours to the arrival circle for the time objective.
    pub score: f64,
    pub fuel_t: f64,
    pub reach_h: f64,
    /// The speed offset solved for the candidate (the slowest that arrives in time), kn.
    pub delta_kn: f64,
    /// The offset sailed: the solved one plus the candidate's extra speed, kn.
    pub applied_kn: f64,
}

/// Sails candidates and scores them.
pub struct Evaluator<'a> {
    pub world: &'a World,
    pub objective: Objective,
    /// Enter the arrival circle by this, hours from the start.
    pub target_h: f64,
    /// Block of each step of the episode.
    pub block_of: Vec<usize>,
    pub clear_nm: f64,
    pub sims: AtomicU64,
}

/// How close to the target arrival the speed offset is solved, hours (0.07 s): slack in the
/// arrival is fuel, and a looser solve would hide the small gains of evening out the speeds.
const REACH_TOL_H: f64 = 2e-5;

impl<'a> Evaluator<'a> {
    /// The per-step speeds of `shape` shifted by `delta`, within the ship's range.
    pub fn speeds(&self, shape: &[f64], delta: f64) -> Vec<f64> {
        let o = &self.world.scenario.own_ship;
        match self.objective {
            Objective::Time => vec![o.stw_max_kn; self.block_of.len()],
            Objective::Fuel => self
                .block_of
                .iter()
                .map(|&b| (shape[b] + delta).clamp(o.stw_min_kn, o.stw_max_kn))
                .collect(),
        }
    }

    fn run(&self, wps: &[LatLon], speeds: Vec<f64>, record: bool, costed: bool) -> Sailed {
        self.sims.fetch_add(1, Ordering::Relaxed);
        let mut f = Follower::new(wps.to_vec(), speeds);
        sail_costed(self.world, &mut f, record, costed)
    }

    /// Sails the candidate (its δ solved from `delta0` on) and returns the sailing too.
    pub fn sail_best(
        &self,
        wps: &[LatLon],
        shape: &[f64],
        extra_kn: f64,
        delta0: f64,
    ) -> Option<(Scored, Sailed)> {
        let sc = self.score(wps, shape, extra_kn, delta0)?;
        let sailed = self.run(wps, self.speeds(shape, sc.applied_kn), true, true);
        Some((sc, sailed))
    }

    /// The candidate's score, `None` when it is infeasible: a leg near land, a grounding, no
    /// arrival, or (fuel objective) no speed within the ship's range that arrives in time.
    /// `extra_kn` (≥ 0) sails faster than the slowest schedule that arrives in time: a fuel
    /// model need not rise with speed everywhere (a learned one may not), so arriving at the
    /// deadline is tried against arriving early.
    pub fn score(
        &self,
        wps: &[LatLon],
        shape: &[f64],
        extra_kn: f64,
        delta0: f64,
    ) -> Option<Scored> {
        if extra_kn < 0.0 {
            return None;
        }
        if !wps
            .windows(2)
            .all(|w| leg_clear(self.world, w[0], w[1], self.clear_nm))
        {
            return None;
        }
        // The arrival time is solved without the fuel model; the solution is then costed.
        let sail_at = |d: f64, costed: bool| {
            let r = self.run(wps, self.speeds(shape, d), false, costed);
            (!r.grounded).then_some(r)
        };
        let eval = |d: f64| sail_at(d, false);
        if self.objective == Objective::Time {
            let r = sail_at(0.0, true)?;
            r.arrival_step?;
            return Some(Scored {
                score: r.reach_h,
                fuel_t: r.fuel_t,
                reach_h: r.reach_h,
                delta_kn: 0.0,
                applied_kn: 0.0,
            });
        }
        let d = self.solve_delta(shape, delta0, &eval)?;
        let r = sail_at(d + extra_kn, true)?;
        r.arrival_step?;
        Some(Scored {
            score: r.fuel_t,
            fuel_t: r.fuel_t,
            reach_h: r.reach_h,
            delta_kn: d,
            applied_kn: d + extra_kn,
        })
    }

    /// The largest δ (slowest plan) that still enters the arrival circle by the target, to
    /// [`REACH_TOL_H`]: secant steps from `delta0` (the first along the slope a uniform change
    /// of speed gives), kept inside the bracket found so far and bisecting when they leave it.
    fn solve_delta(
        &self,
        shape: &[f64],
        delta0: f64,
        eval: &dyn Fn(f64) -> Option<Sailed>,
    ) -> Option<f64> {
        let o = &self.world.scenario.own_ship;
        // Below `lo` every step is at the slowest speed, above `hi` at the fastest.
        let lo = o.stw_min_kn - shape.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let hi = o.stw_max_kn - shape.iter().cloned().fold(f64::INFINITY, f64::min);
        let g = |r: &Sailed| r.reach_h - self.target_h;
        let ok = |f: f64| (-REACH_TOL_H..=0.0).contains(&f);
        // Bracket: `late` (g > 0) and `early` (g ≤ 0) ends, as far as known.
        let (mut late, mut early) = ((lo, f64::NAN), (hi, f64::NAN));
        let mut x = delta0.clamp(lo, hi);
        let mut prev: Option<(f64, f64)> = None;
        let mut best_early: Option<f64> = None;
        for _ in 0..40 {
            let r = eval(x)?;
            let f = g(&r);
            if ok(f) {
                return Some(x);
            }
            if f > 0.0 {
                if x >= hi {
                    return None; // late at full speed
                }
                late = (x, f);
            } else {
                if x <= lo {
                    return Some(x); // early at the slowest speed: nothing to save
                }
                early = (x, f);
            }
            let vbar = (r.distance_nm / r.reach_h.max(1e-6)).max(1.0);
            let slope = match prev {
                Some((px, pf)) if (x - px).abs() > 1e-12 && (f - pf).abs() > 1e-12 => {
                    (f - pf) / (x - px)
                }
                _ => -r.reach_h / vbar,
            };
            if f <= 0.0 {
                best_early = Some(x);
            }
            prev = Some((x, f));
            let mut nx = x - f / slope.min(-1e-9);
            // Aim a hair to the early side, so the root is approached from where it is feasible.
            nx += REACH_TOL_H / 2.0 / slope.abs().max(1e-9);
            let (a, b) = (late.0.max(lo), early.0.min(hi));
            // A jump in the arrival time (a waypoint passed a step sooner) can leave no root
            // within the tolerance: take the early end once the bracket is this tight.
            if !late.1.is_nan() && !early.1.is_nan() && b - a < 1e-4 {
                break;
            }
            if !nx.is_finite() || nx <= a || nx >= b {
                nx = if late.1.is_nan() || early.1.is_nan() {
                    // Unbracketed: step on past the bound with the slope, doubling.
                    (x - 2.0 * f / slope.min(-1e-9)).clamp(lo, hi)
                } else {
                    0.5 * (a + b)
                };
            }
            if (nx - x).abs() < 1e-12 {
                break;
            }
            x = nx;
        }
        best_early
    }
}

/// What the pattern search did.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SearchStats {
    /// Candidates scored.
    pub evaluations: u64,
    /// Voyages sailed (several per candidate while its speed offset is solved).
    pub voyages: u64,
    /// Sweeps over the coordinates.
    pub sweeps: u64,
}

/// Pattern search over the waypoints' offsets (unless `fixed_track`) and the block speeds,
/// from the initial waypoints `base` and the schedule's shape `shape0` (one value per block).
/// Returns the best waypoints, shape and score, or `None` when no candidate tried is feasible.
pub fn search(
    ev: &Evaluator,
    base: &[LatLon],
    shape0: Vec<f64>,
    fixed_track: bool,
    first_step_nm: f64,
) -> Option<(Vec<LatLon>, Vec<f64>, Scored, SearchStats)> {
    let n_blocks = shape0.len();
    let nw = if fixed_track {
        0
    } else {
        base.len().saturating_sub(2)
    };
    // The schedule's blocks and, last, the extra speed over the slowest schedule in time.
    let nb = if ev.objective == Objective::Fuel {
        n_blocks + 1
    } else {
        0
    };
    // Offsets move each turning point square to the chord of its neighbours.
    let normals: Vec<f64> = (1..base.len().saturating_sub(1))
        .map(|i| base[i - 1].bearing_deg(base[i + 1]) + 90.0)
        .collect();
    let place = |x: &[f64]| -> Vec<LatLon> {
        let mut w = base.to_vec();
        for i in 0..nw {
            w[i + 1] = base[i + 1].rhumb_destination(normals[i], x[i]);
        }
        w
    };
    let o = &ev.world.scenario.own_ship;
    let mut x = vec![0.0; nw + nb];
    if nb > 0 {
        x[nw..nw + n_blocks].copy_from_slice(&shape0);
    }
    let split = |y: &[f64]| -> (Vec<f64>, f64) {
        if nb == 0 {
            (Vec::new(), 0.0)
        } else {
            (y[nw..nw + n_blocks].to_vec(), y[nw + n_blocks])
        }
    };
    let mut stats = SearchStats::default();
    let (sh, ex) = split(&x);
    let mut best = ev.score(&place(&x), &sh, ex, (o.stw_min_kn + o.stw_max_kn) / 2.0)?;
    stats.evaluations += 1;
    // Arriving early at a few higher speeds, against arriving at the deadline.
    if nb > 0 {
        for extra in [0.5, 1.0, 2.0, 3.0] {
            let mut y = x.clone();
            y[nw + n_blocks] = extra;
            let (sh, ex) = split(&y);
            stats.evaluations += 1;
            if let Some(sc) = ev.score(&place(&y), &sh, ex, best.delta_kn) {
                if sc.score < best.score {
                    best = sc;
                    x = y;
                }
            }
        }
    }
    let (mut step_w, mut step_v) = (first_step_nm, 0.5);
    let (min_w, min_v) = (0.05, 0.01);
    let budget = 6000;
    while (step_w >= min_w && nw > 0 || step_v >= min_v && nb > 0) && stats.evaluations < budget {
        stats.sweeps += 1;
        let mut improved = false;
        for i in 0..nw + nb {
            let s = if i < nw { step_w } else { step_v };
            if (i < nw && s < min_w) || (i >= nw && s < min_v) {
                continue;
            }
            let try_at = |sign: f64| {
                let mut y = x.clone();
                y[i] += sign * s;
                let (sh, ex) = split(&y);
                let sc = ev.score(&place(&y), &sh, ex, best.delta_kn);
                (y, sc)
            };
            let ((yp, sp), (ym, sm)) = rayon::join(|| try_at(1.0), || try_at(-1.0));
            stats.evaluations += 2;
            for (y, sc) in [(yp, sp), (ym, sm)] {
                if let Some(sc) = sc {
                    if sc.score < best.score - 1e-9 * best.score.abs().max(1.0) {
                        best = sc;
                        x = y;
                        improved = true;
                    }
                }
            }
        }
        if !improved {
            step_w /= 2.0;
            step_v /= 2.0;
        }
    }
    stats.voyages = ev.sims.load(Ordering::Relaxed);
    let (sh, _) = split(&x);
    Some((place(&x), sh, best, stats))
}
