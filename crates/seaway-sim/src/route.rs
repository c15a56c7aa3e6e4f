//! Route planning over water: the shortest sea route from a scenario's start to its
//! destination around land, by A* on a grid over the land raster, then string-pulled. The
//! environment uses it to measure how far a voyage is; the `planner` reference policy sails it.

use crate::scenario::Scenario;
use seaway_core::geo::LatLon;
use seaway_core::land::LandMask;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

#[derive(PartialEq)]
struct Node(f64, usize);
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
    let b = s.region.bbox();
    let n_lat = ((b.lat_max_deg - b.lat_min_deg) / cell_deg).ceil() as i64;
    let n_lon = ((b.lon_max_deg - b.lon_min_deg) / cell_deg).ceil() as i64;
    let center = |i: i64, j: i64| {
        LatLon::new(
            b.lat_min_deg + (i as f64 + 0.5) * cell_deg,
            b.lon_min_deg + (j as f64 + 0.5) * cell_deg,
        )
    };
    // Land cells: any of nine sample points on land.
    let mut land = vec![false; (n_lat * n_lon) as usize];
    for i in 0..n_lat {
        for j in 0..n_lon {
            let c = center(i, j);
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
                for a in -clearance_cells..=clearance_cells {
                    for bb in -clearance_cells..=clearance_cells {
                        let (ii, jj) = (i + a, j + bb);
                        if ii >= 0 && jj >= 0 && ii < n_lat && jj < n_lon {
                            blocked[(ii * n_lon + jj) as usize] = true;
                        }
                    }
                }
            }
        }
    }
    let cell_of = |p: LatLon| {
        (((p.lat_deg - b.lat_min_deg) / cell_deg).floor() as i64).clamp(0, n_lat - 1) * n_lon
            + (((p.lon_deg - b.lon_min_deg) / cell_deg).floor() as i64).clamp(0, n_lon - 1)
    };
    let (start, goal) = (cell_of(s.from()) as usize, cell_of(s.to()) as usize);
    // Start and goal are at sea (the scenario says so) even if the clearance covers them.
    blocked[start] = false;
    blocked[goal] = false;
    let pos = |c: usize| center(c as i64 / n_lon, c as i64 % n_lon);
    let goal_p = pos(goal);
    let mut g = vec![f64::INFINITY; blocked.len()];
    let mut prev = vec![usize::MAX; blocked.len()];
    let mut heap = BinaryHeap::new();
    g[start] = 0.0;
    heap.push(Node(pos(start).distance_nm(goal_p), start));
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
            let cost = g[c] + pos(c).distance_nm(pos(nc));
            if cost < g[nc] {
                g[nc] = cost;
                prev[nc] = c;
                heap.push(Node(cost + pos(nc).distance_nm(goal_p), nc));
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
    let mut pts: Vec<LatLon> = vec![s.from()];
    pts.extend(
        cells[1..cells.len().saturating_sub(1)]
            .iter()
            .map(|&c| pos(c)),
    );
    pts.push(s.to());
    // String pulling: from each kept point, jump to the furthest point whose leg stays clear.
    let clear = |a: LatLon, b: LatLon| {
        !mask.leg_touches_land(a, b, 0.25) && !leg_near_land(mask, a, b, cell_deg * 60.0 * 0.6)
    };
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
    Some(out)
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
