//! Route planning over water: the shortest sea route from a scenario's start to its
//! destination around land, by A* on a grid over the land raster, then string-pulled. The
//! environment uses it to measure how far a voyage is; the `planner` reference policy sails it.

use crate::scenario::Scenario;
use seaway_core::geo::LatLon;
use seaway_core::land::LandMask;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

#[derive(PartialEq)]
pub(crate) struct Node(pub(crate) f64, pub(crate) usize);
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Node {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0)
    }
}

/// A* over a grid of `cell_deg` cells, avoiding cells within `clearance_cells` of land, then
/// string-pulled so legs run straight wherever the sea allows. `None` when no sea route exists.
pub fn plan_route(
    s: &Scenario,
    mask: &LandMask,
    cell_deg: f64,
    clearance_cells: i64,
) -> Option<Vec<LatLon>> {
    let grid = Grid::new(s, cell_deg);
    let mut blocked = grid.blocked(mask, clearance_cells);
    let (start, goal) = (grid.cell_of(s.from()), grid.cell_of(s.to()));
    // Start and goal are at sea (the scenario says so) even if the clearance covers them.
    blocked[start] = false;
    blocked[goal] = false;
    let cells = grid.a_star(&blocked, start, goal)?;
    let mut pts: Vec<LatLon> = vec![s.from()];
    pts.extend(
        cells[1..cells.len().saturating_sub(1)]
            .iter()
            .map(|&c| grid.pos(c)),
    );
    pts.push(s.to());
    Some(string_pull(mask, &pts, cell_deg))
}

/// The planning grid over a scenario's region: `cell_deg` cells, row-major from the south-west.
pub(crate) struct Grid {
    pub(crate) lat0: f64,
    pub(crate) lon0: f64,
    pub(crate) cell_deg: f64,
    pub(crate) n_lat: i64,
    pub(crate) n_lon: i64,
}

impl Grid {
    pub(crate) fn new(s: &Scenario, cell_deg: f64) -> Grid {
        let b = s.region.bbox();
        Grid {
            lat0: b.lat_min_deg,
            lon0: b.lon_min_deg,
            cell_deg,
            n_lat: ((b.lat_max_deg - b.lat_min_deg) / cell_deg).ceil() as i64,
            n_lon: ((b.lon_max_deg - b.lon_min_deg) / cell_deg).ceil() as i64,
        }
    }

    fn center(&self, i: i64, j: i64) -> LatLon {
        LatLon::new(
            self.lat0 + (i as f64 + 0.5) * self.cell_deg,
            self.lon0 + (j as f64 + 0.5) * self.cell_deg,
        )
    }

    /// The centre of cell `c`.
    pub(crate) fn pos(&self, c: usize) -> LatLon {
        self.center(c as i64 / self.n_lon, c as i64 % self.n_lon)
    }

    /// The cell holding `p` (clamped to the grid).
    pub(crate) fn cell_of(&self, p: LatLon) -> usize {
        let i = (((p.lat_deg - self.lat0) / self.cell_deg).floor() as i64).clamp(0, self.n_lat - 1);
        let j = (((p.lon_deg - self.lon0) / self.cell_deg).floor() as i64).clamp(0, self.n_lon - 1);
        (i * self.n_lon + j) as usize
    }

    /// Cells a route may not enter: land (any of nine sample points on land) and every cell
    /// within `clearance` cells of it.
    pub(crate) fn blocked(&self, mask: &LandMask, clearance: i64) -> Vec<bool> {
        let (n_lat, n_lon, cell_deg) = (self.n_lat, self.n_lon, self.cell_deg);
        let mut land = vec![false; (n_lat * n_lon) as usize];
        for i in 0..n_lat {
            for j in 0..n_lon {
                let c = self.center(i, j);
                land[(i * n_lon + j) as usize] = (-1..=1).any(|a| {
                    (-1..=1).any(|bb| {
                        mask.is_land(LatLon::new(
                            c.lat_deg + a as f64 * cell_deg / 2.0,
                            c.lon_deg + bb as f64 * cell_deg / 2.0,
                        ))
                    })
                });
            }
        }
        let mut blocked = land.clone();
        for i in 0..n_lat {
            for j in 0..n_lon {
                if land[(i * n_lon + j) as usize] {
                    for a in -clearance..=clearance {
                        for bb in -clearance..=clearance {
                            let (ii, jj) = (i + a, j + bb);
                            if ii >= 0 && jj >= 0 && ii < n_lat && jj < n_lon {
                                blocked[(ii * n_lon + jj) as usize] = true;
                            }
                        }
                    }
                }
            }
        }
        blocked
    }

    /// The shortest path of cells from `start` to `goal` through open cells (A* with the
    /// great-circle distance to the goal), or `None` when there is none.
    fn a_star(&self, blocked: &[bool], start: usize, goal: usize) -> Option<Vec<usize>> {
        let (n_lat, n_lon) = (self.n_lat, self.n_lon);
        let goal_p = self.pos(goal);
        let mut g = vec![f64::INFINITY; blocked.len()];
        let mut prev = vec![usize::MAX; blocked.len()];
        let mut heap = BinaryHeap::new();
        g[start] = 0.0;
        heap.push(Node(self.pos(start).distance_nm(goal_p), start));
        while let Some(Node(_, c)) = heap.pop() {
            if c == goal {
                break;
            }
            let (i, j) = (c as i64 / n_lon, c as i64 % n_lon);
            for (di, dj) in [
                (-1, -1),
                (-1, 0),
                (-1, 1),
                (0, -1),
                (0, 1),
                (1, -1),
                (1, 0),
                (1, 1),
            ] {
                let (ii, jj) = (i + di, j + dj);
                if ii < 0 || jj < 0 || ii >= n_lat || jj >= n_lon {
                    continue;
                }
                let nc = (ii * n_lon + jj) as usize;
                if blocked[nc] {
                    continue;
                }
                let cost = g[c] + self.pos(c).distance_nm(self.pos(nc));
                if cost < g[nc] {
                    g[nc] = cost;
                    prev[nc] = c;
                    heap.push(Node(cost + self.pos(nc).distance_nm(goal_p), nc));
                }
            }
        }
        if !g[goal].is_finite() {
            return None;
        }
        let mut cells = vec![goal];
        while let Some(&c) = cells.last() {
            if c == start {
                break;
            }
            cells.push(prev[c]);
        }
        cells.reverse();
        Some(cells)
    }
}

/// String pulling: from each kept point, jump to the furthest point whose leg stays clear of
/// land, so legs run straight wherever the sea allows.
fn string_pull(mask: &LandMask, pts: &[LatLon], cell_deg: f64) -> Vec<LatLon> {
    let clear = |a: LatLon, b: LatLon| leg_clear(mask, a, b, cell_deg * 60.0 * 0.6);
    let mut out = vec![pts[0]];
    let mut i = 0;
    while i + 1 < pts.len() {
        let mut j = pts.len() - 1;
        while j > i + 1 && !clear(pts[i], pts[j]) {
            j -= 1;
        }
        out.push(pts[j]);
        i = j;
    }
    out
}

/// Is the leg over water with `margin_nm` to spare on either side (no margin when it is 0)?
pub(crate) fn leg_clear(mask: &LandMask, a: LatLon, b: LatLon, margin_nm: f64) -> bool {
    !mask.leg_touches_land(a, b, 0.25)
        && (margin_nm <= 0.0 || !leg_near_land(mask, a, b, margin_nm))
}

/// Does a leg pass within `margin_nm` of land (checked on both sides at a few offsets)?
fn leg_near_land(mask: &LandMask, a: LatLon, b: LatLon, margin_nm: f64) -> bool {
    let brg = a.bearing_deg(b);
    [-margin_nm, margin_nm].iter().any(|off| {
        let a2 = a.destination(brg + 90.0, *off);
        let b2 = b.destination(brg + 90.0, *off);
        mask.leg_touches_land(a2, b2, 0.5)
    })
}
