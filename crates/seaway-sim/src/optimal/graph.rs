//! The global stage: a time-dependent search over a grid of sea nodes, with a choice of speed on
//! every edge, for the track that trades fuel against time at a price λ per hour.
//!
//! Minimising fuel subject to a deadline is relaxed to minimising `fuel + λ · time` (a
//! Lagrangian relaxation); for a given λ that is a shortest-path problem whose edge cost, at the
//! departure time the label carries, is `min over v of (rate(v) + λ) · length / SOG(v)`, SOG
//! being what speed v through water makes good along the edge in the current at its midpoint
//! then. A* (the great-circle distance to the goal at the best cost per mile any speed could
//! reach with the strongest current behind it) finds it; λ is then searched until the track
//! arrives by the deadline. Land enters as closed nodes (land and a clearance around it) and
//! edges whose leg touches land. The rates are the fuel model's along the voyage
//! ([`speed_rates`]): the track is chosen on them; the refinement that follows
//! ([`super::refine`]) costs every step with the model itself.

use crate::env::{step_fuel_rate, World};
use crate::motion::OwnShipState;
use crate::route::{Grid, Node};
use seaway_core::geo::{LatLon, MS_PER_KN};
use std::collections::BinaryHeap;

/// The fuel rate (t/h) at each speed through water of a grid of speeds, as the environment's
/// fuel model charges it sailing steadily in still water, averaged over points along the
/// straight line from start to destination and times across the window; made non-decreasing
/// in speed.
pub fn speed_rates(world: &World, speeds: &[f64]) -> Vec<f64> {
    let s = &world.scenario;
    let (from, to) = (s.from(), s.to());
    let dt_h = s.time.step_min / 60.0;
    let mut out: Vec<f64> = speeds
        .iter()
        .map(|&v| {
            let mut sum = 0.0;
            let mut n = 0.0;
            for i in 0..5 {
                for j in 0..3 {
                    let p = from.interpolate(to, (i as f64 + 0.5) / 5.0);
                    let t =
                        s.start_ms() + ((j as f64 + 0.5) / 3.0 * s.time.window_h * 3.6e6) as i64;
                    let h = from.bearing_deg(to);
                    let st = OwnShipState {
                        pos: p,
                        heading_deg: h,
                        stw_kn: v,
                        sog_kn: v,
                        cog_deg: h,
                    };
                    sum += step_fuel_rate(world, &st, v, Default::default(), v * dt_h, t);
                    n += 1.0;
                }
            }
            sum / n
        })
        .collect();
    for i in 1..out.len() {
        out[i] = out[i].max(out[i - 1]);
    }
    out
}

/// A track found by the graph: node positions (the start and destination themselves at the
/// ends), the time at each (hours from the start), the speed through water of each edge and
/// the fuel the rates give.
#[derive(Debug, Clone)]
pub struct GraphTrack {
    pub points: Vec<LatLon>,
    pub times_h: Vec<f64>,
    pub stw_kn: Vec<f64>,
    pub fuel_t: f64,
    pub arrival_h: f64,
}

/// The grid graph over a scenario's region.
pub struct SeaGraph<'a> {
    world: &'a World,
    grid: Grid,
    open: Vec<bool>,
    dirs: Vec<(i64, i64)>,
    /// Per node and direction: 0 not yet checked, 1 open, 2 touches land.
    edge_state: Vec<u8>,
    start: usize,
    goal: usize,
    /// Speeds through water the search chooses among, and the rate at each.
    speeds: Vec<f64>,
    rates: Vec<f64>,
    /// The strongest current anywhere in the region during the voyage, kn (for the bound).
    c_max_kn: f64,
    /// Work done: nodes expanded and edges costed, over every search.
    pub expanded: u64,
    pub edges_costed: u64,
}

/// The directions of a stencil of radius `r`: every (di, dj) with |di|, |dj| ≤ r in lowest
/// terms (r = 1: 8 directions, 2: 16, 3: 32).
pub fn stencil(r: i64) -> Vec<(i64, i64)> {
    fn gcd(a: i64, b: i64) -> i64 {
        if b == 0 {
            a.abs()
        } else {
            gcd(b, a % b)
        }
    }
    let mut d = Vec::new();
    for di in -r..=r {
        for dj in -r..=r {
            if (di, dj) != (0, 0) && gcd(di, dj) == 1 {
                d.push((di, dj));
            }
        }
    }
    d
}

impl<'a> SeaGraph<'a> {
    /// The graph of `cell_nm` cells (clearance of one cell from land) and a stencil of radius
    /// `stencil_r`, choosing among `speeds` with their `rates`; `None` when the start's or the
    /// destination's cell is walled in.
    pub fn new(
        world: &'a World,
        cell_nm: f64,
        stencil_r: i64,
        speeds: Vec<f64>,
        rates: Vec<f64>,
    ) -> SeaGraph<'a> {
        let s = &world.scenario;
        let grid = Grid::new(s, cell_nm / 60.0);
        let mut open: Vec<bool> = grid
            .blocked(&world.mask, 1)
            .into_iter()
            .map(|b| !b)
            .collect();
        let (start, goal) = (grid.cell_of(s.from()), grid.cell_of(s.to()));
        open[start] = true;
        open[goal] = true;
        let dirs = stencil(stencil_r);
        let edge_state = vec![0u8; open.len() * dirs.len()];
        let c_max_kn = max_current_kn(world, &grid);
        SeaGraph {
            world,
            grid,
            open,
            dirs,
            edge_state,
            start,
            goal,
            speeds,
            rates,
            c_max_kn,
            expanded: 0,
            edges_costed: 0,
        }
    }

    /// Open (sea) nodes.
    pub fn nodes(&self) -> usize {
        self.open.iter().filter(|&&o| o).count()
    }

    /// Directed edges between open nodes that the stencil offers (before the land check of
    /// each leg, made when the search first needs it).
    pub fn edges(&self) -> usize {
        let (n_lat, n_lon) = (self.grid.n_lat, self.grid.n_lon);
        let mut n = 0;
        for c in 0..self.open.len() {
            if !self.open[c] {
                continue;
            }
            let (i, j) = (c as i64 / n_lon, c as i64 % n_lon);
            for &(di, dj) in &self.dirs {
                let (ii, jj) = (i + di, j + dj);
                if ii >= 0
                    && jj >= 0
                    && ii < n_lat
                    && jj < n_lon
                    && self.open[(ii * n_lon + jj) as usize]
                {
                    n += 1;
                }
            }
        }
        n
    }

    pub fn directions(&self) -> usize {
        self.dirs.len()
    }

    /// A node's position: the start and destination themselves for their cells.
    fn at(&self, c: usize) -> LatLon {
        let s = &self.world.scenario;
        if c == self.start {
            s.from()
        } else if c == self.goal {
            s.to()
        } else {
            self.grid.pos(c)
        }
    }

    /// The neighbour of `c` in direction `d` when the edge is usable.
    fn neighbour(&mut self, c: usize, d: usize) -> Option<usize> {
        let n_lon = self.grid.n_lon;
        let (i, j) = (c as i64 / n_lon, c as i64 % n_lon);
        let (di, dj) = self.dirs[d];
        let (ii, jj) = (i + di, j + dj);
        if ii < 0 || jj < 0 || ii >= self.grid.n_lat || jj >= n_lon {
            return None;
        }
        let nc = (ii * n_lon + jj) as usize;
        if !self.open[nc] {
            return None;
        }
        let k = c * self.dirs.len() + d;
        if self.edge_state[k] == 0 {
            let touches = self
                .world
                .mask
                .leg_touches_land(self.at(c), self.at(nc), 0.25);
            self.edge_state[k] = if touches { 2 } else { 1 };
        }
        (self.edge_state[k] == 1).then_some(nc)
    }

    /// The cheapest way over one edge departing at `t_h`: (cost, hours, fuel t, speed), among
    /// the speeds `lo..hi`; `None` when no speed makes way along it.
    fn edge_cost(
        &mut self,
        a: LatLon,
        b: LatLon,
        t_h: f64,
        lambda: f64,
        lo: usize,
        hi: usize,
    ) -> Option<(f64, f64, f64, f64)> {
        self.edges_costed += 1;
        let len = a.distance_nm(b);
        let brg = a.bearing_deg(b).to_radians();
        let t_ms = self.world.scenario.start_ms() + (t_h * 3.6e6) as i64;
        let cur = self.world.currents.current(a.interpolate(b, 0.5), t_ms);
        let (u, v) = (cur.u_ms / MS_PER_KN, cur.v_ms / MS_PER_KN);
        let along = u * brg.sin() + v * brg.cos();
        let cross = u * brg.cos() - v * brg.sin();
        let mut best: Option<(f64, f64, f64, f64)> = None;
        for k in lo..hi {
            let stw = self.speeds[k];
            let w = stw * stw - cross * cross;
            if w <= 0.0 {
                continue;
            }
            let sog = along + w.sqrt();
            if sog < 0.5 {
                continue;
            }
            let hours = len / sog;
            let cost = (self.rates[k] + lambda) * hours;
            if best.is_none_or(|b| cost < b.0) {
                best = Some((cost, hours, self.rates[k] * hours, stw));
            }
        }
        best
    }

    /// The speeds worth trying at price `lambda`: those within 2 kn of the still-water best
    /// speed `argmin (rate(v) + λ) / v`.
    fn speed_window(&self, lambda: f64) -> (usize, usize, f64) {
        let mut best = (f64::INFINITY, 0);
        for (k, &v) in self.speeds.iter().enumerate() {
            let c = (self.rates[k] + lambda) / v.max(1e-9);
            if c < best.0 {
                best = (c, k);
            }
        }
        let step = if self.speeds.len() > 1 {
            self.speeds[1] - self.speeds[0]
        } else {
            1.0
        };
        let w = (2.0 / step).ceil() as usize;
        let lo = best.1.saturating_sub(w);
        let hi = (best.1 + w + 1).min(self.speeds.len());
        // The bound: the cheapest cost per mile with the strongest current behind.
        let bound = (lo..hi)
            .map(|k| (self.rates[k] + lambda) / (self.speeds[k] + self.c_max_kn))
            .fold(f64::INFINITY, f64::min);
        (lo, hi, bound)
    }

    /// The track minimising `fuel + λ · hours` from start to destination, departing at the
    /// scenario's start; `None` when the destination cannot be reached over the graph.
    pub fn search(&mut self, lambda: f64) -> Option<GraphTrack> {
        let (lo, hi, per_nm) = self.speed_window(lambda);
        let n = self.open.len();
        let mut g = vec![f64::INFINITY; n];
        let mut lab = vec![(0.0f64, 0.0f64, 0.0f64); n]; // (hours, fuel, stw in)
        let mut prev = vec![usize::MAX; n];
        let mut closed = vec![false; n];
        let goal_p = self.at(self.goal);
        let mut heap = BinaryHeap::new();
        g[self.start] = 0.0;
        heap.push(Node(0.0, self.start));
        while let Some(Node(_, c)) = heap.pop() {
            if closed[c] {
                continue;
            }
            closed[c] = true;
            self.expanded += 1;
            if c == self.goal {
                break;
            }
            let a = self.at(c);
            for d in 0..self.dirs.len() {
                let Some(nc) = self.neighbour(c, d) else {
                    continue;
                };
                if closed[nc] {
                    continue;
                }
                let b = self.at(nc);
                let Some((cost, hours, fuel, stw)) = self.edge_cost(a, b, lab[c].0, lambda, lo, hi)
                else {
                    continue;
                };
                let gn = g[c] + cost;
                if gn < g[nc] {
                    g[nc] = gn;
                    prev[nc] = c;
                    lab[nc] = (lab[c].0 + hours, lab[c].1 + fuel, stw);
                    heap.push(Node(gn + per_nm * b.distance_nm(goal_p), nc));
                }
            }
        }
        if !g[self.goal].is_finite() {
            return None;
        }
        let mut cells = vec![self.goal];
        while let Some(&c) = cells.last() {
            if c == self.start {
                break;
            }
            cells.push(prev[c]);
        }
        cells.reverse();
        let end = lab[self.goal];
        Some(GraphTrack {
            points: cells.iter().map(|&c| self.at(c)).collect(),
            times_h: cells.iter().map(|&c| lab[c].0).collect(),
            stw_kn: cells[1..].iter().map(|&c| lab[c].2).collect(),
            fuel_t: end.1,
            arrival_h: end.0,
        })
    }
}

/// The strongest current over the grid's nodes at the start, the middle and the end of the
/// episode (every fourth node), kn, with a margin for what lies between the samples.
fn max_current_kn(world: &World, grid: &Grid) -> f64 {
    let s = &world.scenario;
    let span_ms = (s.time.window_h * (1.0 + s.episode.overtime_fraction) * 3.6e6) as i64;
    let mut m: f64 = 0.0;
    for t in [0, span_ms / 2, span_ms] {
        for i in (0..grid.n_lat).step_by(4) {
            for j in (0..grid.n_lon).step_by(4) {
                let c = (i * grid.n_lon + j) as usize;
                let cur = world.currents.current(grid.pos(c), s.start_ms() + t);
                m = m.max(cur.speed_kn());
            }
        }
    }
    m * 1.1 + 0.05
}
