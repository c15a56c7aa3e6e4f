//! The speed schedule along a given track: dynamic programming over (distance along the track,
//! time step), with a choice of speed through water at every step, in the currents of that
//! place and time. It is exact in time where the graph's λ-search is not (a label there keeps
//! one arrival time per node), so a current that turns is waited for or raced to when that
//! pays; it costs with the same still-water rates as the graph, and the refinement then polishes
//! the schedule with the fuel model itself.

use crate::env::World;
use seaway_core::geo::{LatLon, MS_PER_KN};

/// A track as a polyline with the distance along it to each vertex.
struct Polyline {
    pts: Vec<LatLon>,
    at_nm: Vec<f64>,
    bearing_deg: Vec<f64>,
}

impl Polyline {
    fn new(pts: &[LatLon]) -> Polyline {
        let mut at_nm = vec![0.0];
        let mut bearing_deg = Vec::new();
        for w in pts.windows(2) {
            at_nm.push(at_nm.last().copied().unwrap_or(0.0) + w[0].distance_nm(w[1]));
            bearing_deg.push(w[0].bearing_deg(w[1]));
        }
        Polyline {
            pts: pts.to_vec(),
            at_nm,
            bearing_deg,
        }
    }

    fn length_nm(&self) -> f64 {
        self.at_nm.last().copied().unwrap_or(0.0)
    }

    /// The point `s` nm along, and the bearing of its leg.
    fn at(&self, s: f64) -> (LatLon, f64) {
        let i = match self.at_nm.binary_search_by(|a| a.total_cmp(&s)) {
            Ok(i) => i.min(self.bearing_deg.len().saturating_sub(1)),
            Err(i) => i
                .saturating_sub(1)
                .min(self.bearing_deg.len().saturating_sub(1)),
        };
        let len = self.at_nm[i + 1] - self.at_nm[i];
        let f = if len > 0.0 {
            ((s - self.at_nm[i]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (
            self.pts[i].interpolate(self.pts[i + 1], f),
            self.bearing_deg[i],
        )
    }
}

/// The cheapest speed per step (under `rates` at `speeds`) that sails `track` into the arrival
/// circle by step `deadline_steps`, or `None` when no schedule does. Distance is binned at
/// `bin_nm`.
pub fn speed_schedule(
    world: &World,
    track: &[LatLon],
    speeds: &[f64],
    rates: &[f64],
    deadline_steps: usize,
) -> Option<Vec<f64>> {
    let s = &world.scenario;
    let line = Polyline::new(track);
    let goal_nm = (line.length_nm() - s.curriculum.omega_final_nm).max(0.0);
    let bin_nm = (goal_nm / 2000.0).max(0.05);
    let bins = (goal_nm / bin_nm).ceil() as usize + 1;
    let dt_h = s.time.step_min / 60.0;
    let k_max = deadline_steps.min(world.max_steps).max(1);
    // Each bin's place and leg bearing, found once for every step.
    let at: Vec<(LatLon, f64)> = (0..bins).map(|i| line.at(i as f64 * bin_nm)).collect();
    // value[k][i]: least fuel to be at bin i after k steps; choice: (speed index, previous bin).
    let mut value = vec![f64::INFINITY; bins];
    value[0] = 0.0;
    let mut choice: Vec<Vec<(u16, u32)>> = Vec::with_capacity(k_max);
    let mut best: Option<(f64, usize, usize, u16)> = None; // (fuel, step, from bin, speed)
    for k in 0..k_max {
        let t_ms = s.start_ms() + (k as f64 * dt_h * 3.6e6) as i64;
        let mut next = vec![f64::INFINITY; bins];
        let mut ch = vec![(u16::MAX, u32::MAX); bins];
        for (i, &f0) in value.iter().enumerate() {
            if !f0.is_finite() {
                continue;
            }
            let (p, brg) = at[i];
            let cur = world.currents.current(p, t_ms);
            let b = brg.to_radians();
            let (u, v) = (cur.u_ms / MS_PER_KN, cur.v_ms / MS_PER_KN);
            let along = u * b.sin() + v * b.cos();
            let cross = u * b.cos() - v * b.sin();
            for (j, (&stw, &rate)) in speeds.iter().zip(rates).enumerate() {
                let w = stw * stw - cross * cross;
                if w <= 0.0 {
                    continue;
                }
                let sog = along + w.sqrt();
                if sog <= 0.0 {
                    continue;
                }
                let f = f0 + rate * dt_h;
                let reach = i as f64 * bin_nm + sog * dt_h;
                if reach >= goal_nm {
                    if best.is_none_or(|b| f < b.0) {
                        best = Some((f, k + 1, i, j as u16));
                    }
                    continue;
                }
                let n = (reach / bin_nm).round() as usize;
                if f < next[n] {
                    next[n] = f;
                    ch[n] = (j as u16, i as u32);
                }
            }
        }
        choice.push(ch);
        value = next;
    }
    let (_, steps, mut bin, last) = best?;
    let mut out = vec![speeds[last as usize]];
    for k in (1..steps).rev() {
        let (j, prev) = choice[k - 1][bin];
        out.push(speeds[j as usize]);
        bin = prev as usize;
    }
    out.reverse();
    Some(out)
}
