//! The embedded default traffic of the default region (docs/design/spec.md section 5): a seeded generator of
//! AIS-like tracks south of Sri Lanka, in the same form as imported tracks.
//!
//! - **Where ships go.** Through-traffic follows a lane network read off the MARNET/searoute
//!   shipping-lane lines of the region (`data/lanes/marnet_searoute.geojson`, from the
//!   PyPI package `searoute` 1.6.0, Apache-2.0; the network derives from Eurostat searoute and
//!   Oak Ridge National Laboratory's shipping lanes), with their waypoints written below as
//!   constants. Ships sail the shortest lane route between two gates (the region's exits and the
//!   port of Colombo), keeping to starboard of the lane centre as traffic-separation schemes
//!   make them, so two-way traffic does not share one line. Fishing vessels work grounds near
//!   the coasts.
//! - **Who they are.** Ship-type mix, sizes and speeds are figures measured on the real sets in
//!   `data/ais` (constants below, each with its source).
//! - **How they move.** Speed through a voyage wanders around a per-ship cruise speed (AR(1),
//!   σ 0.3 kn); the lateral offset from the lane wanders too (AR(1), σ 0.15 nm per minute).
//!   Every point is checked against the embedded land: a ship that would be on land is drawn
//!   back towards the lane centre, which is itself at sea (a test checks every lane).
//! - **How many.** `vessels` ships are present at every moment: each of `vessels` slots starts
//!   with a ship part-way along its voyage and, when it leaves the region, a new ship enters.

use crate::tracks::TracksMeta;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use seaway_core::geo::{angle_diff_deg, BBox, LatLon};
use seaway_core::land::{Land, LandMask, DEFAULT_REGION};
use seaway_core::time::{UnixMs, MS_PER_H, MS_PER_MIN};
use seaway_core::track::{Track, TrackPoint, VesselStatic};
use serde::{Deserialize, Serialize};

/// Lane nodes: (name, lat °N, lon °E). Gates on the region's edge carry the name of where the
/// traffic goes beyond it. Waypoints from marnet_searoute.geojson, clipped to 2–10°N, 76–88°E.
const NODES: [(&str, f64, f64); 16] = [
    ("dondra_west", 5.80, 80.10),
    ("dondra_east", 5.90, 81.90),
    ("trincomalee_junction", 7.25, 82.25),
    ("colombo", 6.95, 79.78),
    ("comorin", 7.90, 77.10),
    ("mannar_west", 6.39, 78.02),
    ("mannar_east", 6.67, 78.87),
    ("gate_arabian_sea", 6.96, 76.0),
    ("gate_maldives", 4.77, 76.0),
    ("gate_india_west_coast", 9.0, 76.0),
    ("gate_chennai", 10.0, 81.65),
    ("gate_bay_of_bengal", 10.0, 84.98),
    ("gate_malacca", 6.34, 88.0),
    ("gate_sunda", 2.0, 87.26),
    ("gate_cape_route", 2.0, 79.12),
    ("gate_chagos", 2.0, 80.64),
];

/// A lane edge: two node indices and the waypoints (lat, lon) between them.
type Edge = (usize, usize, &'static [(f64, f64)]);

/// Lane edges between node indices, with intermediate waypoints (lat, lon).
const EDGES: [Edge; 18] = [
    (0, 1, &[]),               // Dondra Head traffic separation scheme
    (0, 3, &[(6.42, 79.83)]),  // Dondra to Colombo
    (3, 6, &[]),               // Colombo to the Gulf of Mannar approach
    (0, 6, &[]),               // Dondra to Cape Comorin route
    (6, 5, &[]),               //
    (6, 4, &[]),               // to Cape Comorin
    (5, 7, &[]),               // to the Arabian Sea, Gulf and Red Sea
    (0, 8, &[(4.91, 76.55)]),  // to the Maldives and the Eight Degree Channel
    (4, 9, &[]),               // up the Indian west coast
    (1, 2, &[(6.12, 81.96)]),  // Dondra to Trincomalee
    (2, 10, &[]),              // to Chennai
    (2, 11, &[]),              // to Kolkata and the head of the Bay
    (1, 12, &[(6.2, 85.95)]),  // to Malacca
    (1, 13, &[]),              // to the Sunda Strait and Australia
    (1, 14, &[(2.61, 79.55)]), // to the Cape of Good Hope
    (1, 15, &[]),              // to Chagos and the southern Indian Ocean
    (3, 5, &[]),               // Colombo to the Arabian Sea
    (11, 12, &[(8.5, 86.4)]),  // Bay of Bengal to Malacca, outside Sri Lanka
];

/// Where voyages start and end, with their share of through-traffic. The east–west flow past
/// Dondra Head (Malacca to Suez and the Gulf) dominates; Colombo is the region's hub port.
const GATES: [(usize, f64); 10] = [
    (7, 0.22),  // Arabian Sea
    (12, 0.24), // Malacca
    (3, 0.15),  // Colombo
    (11, 0.08), // Bay of Bengal
    (10, 0.05), // Chennai
    (9, 0.06),  // Indian west coast
    (8, 0.06),  // Maldives
    (14, 0.05), // Cape route
    (13, 0.05), // Sunda
    (15, 0.04), // Chagos
];

/// Size and speed of a ship class: quartiles (p25, p50, p75) of LOA (m), beam (m), and SOG (kn)
/// of vessels under way (SOG ≥ 3 kn).
struct ClassFigures {
    ais_code: u32,
    share: f64,
    loa_m: (f64, f64, f64),
    beam_m: (f64, f64, f64),
    sog_kn: (f64, f64, f64),
}

/// Lane traffic. Shares: vessels of LOA ≥ 100 m in NOAA MarineCadastre AIS 2022-01-03 (first
/// 99,999 rows, 1,619 such vessels): cargo 58 %, tanker 24 %, other 12 %, passenger 6 %.
/// Sizes: all vessels of the class in the same set (cargo n = 1,001, tanker n = 396; passenger
/// and other from vessels ≥ 100 m). Speeds: position reports of vessels ≥ 100 m under way in the
/// same set (cargo n = 2,754, tanker 1,537, passenger 854, other 361).
const LANE_CLASSES: [ClassFigures; 4] = [
    ClassFigures {
        ais_code: 70,
        share: 0.58,
        loa_m: (179.0, 199.0, 248.0),
        beam_m: (27.0, 32.0, 32.0),
        sog_kn: (8.9, 11.2, 13.6),
    },
    ClassFigures {
        ais_code: 80,
        share: 0.24,
        loa_m: (179.0, 183.0, 243.0),
        beam_m: (27.0, 32.0, 42.0),
        sog_kn: (7.7, 10.7, 12.5),
    },
    ClassFigures {
        ais_code: 90,
        share: 0.12,
        loa_m: (110.0, 130.0, 160.0),
        beam_m: (18.0, 22.0, 26.0),
        sog_kn: (4.8, 6.9, 9.1),
    },
    ClassFigures {
        ais_code: 60,
        share: 0.06,
        loa_m: (120.0, 180.0, 230.0),
        beam_m: (20.0, 26.0, 30.0),
        sog_kn: (11.7, 15.2, 16.7),
    },
];

/// Fishing vessels: sizes and speeds of the 53 fishing vessels of the Danish North Sea set
/// (2022-11-01 09:35–10:35; 3,066 reports under way), LOA (16, 18, 22) m, beam (4, 6, 6) m,
/// SOG (4.2, 6.7, 8.1) kn. They were 26 % of that set's vessels; offshore of the lanes here
/// seaway uses 15 % of the vessels present.
const FISHING: ClassFigures = ClassFigures {
    ais_code: 30,
    share: 0.15,
    loa_m: (16.0, 18.0, 22.0),
    beam_m: (4.0, 6.0, 6.0),
    sog_kn: (4.2, 6.7, 8.1),
};

/// Fishing grounds near the coasts (lat, lon): off Galle–Matara, Hambantota, Negombo, Batticaloa,
/// Trincomalee, the Kerala and Tamil Nadu coasts.
const GROUNDS: [(f64, f64); 7] = [
    (5.85, 80.45),
    (6.0, 81.2),
    (7.2, 79.65),
    (7.8, 81.85),
    (8.7, 81.35),
    (8.3, 76.75),
    (8.6, 78.4),
];

/// Maritime Identification Digits of flags common in the region (ITU MID list).
const MIDS: [u32; 10] = [417, 419, 477, 563, 636, 538, 355, 370, 248, 311];

/// Generator parameters; `seaway ais synth` flags map onto them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthConfig {
    pub region: String,
    pub start_ms: UnixMs,
    pub hours: f64,
    /// Vessels present at any moment.
    pub vessels: usize,
    pub seed: u64,
    pub interval_ms: i64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            region: "default".into(),
            start_ms: seaway_core::time::parse_utc_ms("2024-02-08T00:00:00Z").expect("valid"),
            hours: 24.0,
            vessels: 300,
            seed: 0,
            interval_ms: 10 * MS_PER_MIN,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error("region `{0}`: only `default` (alias `sri-lanka`, 2–10°N 76–88°E) has embedded lanes")]
    UnknownRegion(String),
    #[error("{0}")]
    Invalid(String),
}

/// A lane route as a polyline with cumulative distance.
struct Route {
    pts: Vec<LatLon>,
    cum_nm: Vec<f64>,
}

impl Route {
    fn new(pts: Vec<LatLon>) -> Route {
        let mut cum = vec![0.0];
        for w in pts.windows(2) {
            cum.push(cum.last().unwrap() + w[0].distance_nm(w[1]));
        }
        Route { pts, cum_nm: cum }
    }
    fn length_nm(&self) -> f64 {
        *self.cum_nm.last().unwrap()
    }
    /// Point and along-track bearing at distance `s` from the start.
    fn at(&self, s: f64) -> (LatLon, f64) {
        let s = s.clamp(0.0, self.length_nm());
        let i = match self.cum_nm.iter().position(|c| *c > s) {
            Some(0) | None => self.pts.len().saturating_sub(2).min(self.cum_nm.len() - 2),
            Some(i) => i - 1,
        };
        let seg = self.cum_nm[i + 1] - self.cum_nm[i];
        let f = if seg > 0.0 {
            (s - self.cum_nm[i]) / seg
        } else {
            0.0
        };
        let (a, b) = (self.pts[i], self.pts[i + 1]);
        let p = a.interpolate(b, f.clamp(0.0, 1.0));
        (p, a.bearing_deg(b))
    }
}

fn node(i: usize) -> LatLon {
    LatLon::new(NODES[i].1, NODES[i].2)
}

/// Every lane edge as a polyline from its first node to its second.
fn edge_polyline(e: usize) -> Vec<LatLon> {
    let (a, b, mid) = EDGES[e];
    let mut v = vec![node(a)];
    v.extend(mid.iter().map(|(la, lo)| LatLon::new(*la, *lo)));
    v.push(node(b));
    v
}

/// Shortest lane route between two nodes (Dijkstra over the small graph).
fn shortest_route(from: usize, to: usize) -> Option<Vec<LatLon>> {
    let n = NODES.len();
    let len: Vec<f64> = (0..EDGES.len())
        .map(|e| Route::new(edge_polyline(e)).length_nm())
        .collect();
    let mut dist = vec![f64::INFINITY; n];
    let mut prev: Vec<Option<(usize, usize)>> = vec![None; n];
    let mut done = vec![false; n];
    dist[from] = 0.0;
    loop {
        let u = (0..n)
            .filter(|&i| !done[i] && dist[i].is_finite())
            .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))?;
        if u == to {
            break;
        }
        done[u] = true;
        for (e, (a, b, _)) in EDGES.iter().enumerate() {
            let v = if *a == u {
                *b
            } else if *b == u {
                *a
            } else {
                continue;
            };
            // Gates are ends of voyages, never waypoints of another voyage.
            if v != to && NODES[v].0.starts_with("gate_") {
                continue;
            }
            if dist[u] + len[e] < dist[v] {
                dist[v] = dist[u] + len[e];
                prev[v] = Some((u, e));
            }
        }
    }
    let mut pts: Vec<LatLon> = vec![node(to)];
    let mut cur = to;
    while let Some((p, e)) = prev[cur] {
        let mut poly = edge_polyline(e);
        if EDGES[e].0 != p {
            poly.reverse();
        }
        // poly runs p → cur; we build backwards from `to`.
        for q in poly.iter().rev().skip(1) {
            pts.push(*q);
        }
        cur = p;
    }
    pts.reverse();
    Some(pts)
}

fn lognormal_from_quartiles(q: (f64, f64, f64)) -> (f64, f64) {
    let sigma = ((q.2.ln() - q.0.ln()) / 1.349).max(0.02);
    (q.1.ln(), sigma)
}

fn draw(rng: &mut StdRng, q: (f64, f64, f64), lo: f64, hi: f64) -> f64 {
    let (mu, sigma) = lognormal_from_quartiles(q);
    let z: f64 = Normal::new(0.0, 1.0).unwrap().sample(rng);
    (mu + sigma * z).exp().clamp(lo, hi)
}

struct Generator<'a> {
    cfg: &'a SynthConfig,
    mask: LandMask,
    used_mmsi: std::collections::HashSet<u32>,
    next_track: u64,
}

impl Generator<'_> {
    fn mmsi(&mut self, rng: &mut StdRng) -> u32 {
        loop {
            let m =
                MIDS[rng.random_range(0..MIDS.len())] * 1_000_000 + rng.random_range(0..1_000_000);
            if self.used_mmsi.insert(m) {
                return m;
            }
        }
    }

    fn vessel(&mut self, rng: &mut StdRng, fig: &ClassFigures) -> (VesselStatic, f64) {
        let loa = draw(rng, fig.loa_m, 8.0, 400.0).round();
        let beam = draw(rng, fig.beam_m, 3.0, 60.0).min(loa / 3.0).round();
        let cruise = draw(rng, fig.sog_kn, 3.0, 24.0);
        let n = self.next_track;
        let st = VesselStatic {
            name: Some(format!("SEAWAY {n:05}")),
            ship_type: Some(fig.ais_code),
            length_m: Some(loa),
            beam_m: Some(beam),
            draught_m: Some((loa / 20.0).clamp(1.5, 20.0).round()),
            imo: None,
            callsign: None,
        };
        (st, cruise)
    }

    fn push(
        &mut self,
        out: &mut Vec<Track>,
        mmsi: u32,
        vessel: VesselStatic,
        points: Vec<TrackPoint>,
    ) {
        if points.len() >= 2 {
            self.next_track += 1;
            out.push(Track {
                track_id: self.next_track,
                mmsi,
                vessel,
                points,
            });
        }
    }

    /// One lane slot: voyages one after another, the first already under way at the start.
    fn lane_slot(&mut self, rng: &mut StdRng, out: &mut Vec<Track>) {
        let end = self.cfg.start_ms + (self.cfg.hours * MS_PER_H as f64) as i64;
        let mut t = self.cfg.start_ms;
        let mut first = true;
        while t < end {
            let fig = pick_class(rng);
            let (from, to) = pick_od(rng);
            let route = Route::new(shortest_route(from, to).expect("lane graph is connected"));
            let (st, cruise) = self.vessel(rng, fig);
            let mmsi = self.mmsi(rng);
            let s0 = if first {
                rng.random_range(0.0..route.length_nm() * 0.95)
            } else {
                0.0
            };
            let (points, t_end) = self.sail(rng, &route, s0, cruise, t, end);
            self.push(out, mmsi, st, points);
            t = t_end + self.cfg.interval_ms;
            first = false;
        }
    }

    /// Sails a route from `s0` nm at minute steps; returns the points on the output grid.
    fn sail(
        &self,
        rng: &mut StdRng,
        route: &Route,
        s0: f64,
        cruise_kn: f64,
        t0: UnixMs,
        end: UnixMs,
    ) -> (Vec<TrackPoint>, UnixMs) {
        let n01 = Normal::new(0.0, 1.0).unwrap();
        let mut s = s0;
        let mut sog = cruise_kn;
        // Starboard offset: opposing flows keep apart, as in traffic-separation schemes, and the
        // lane spreads over a few nautical miles.
        let offset_mean = rng.random_range(0.5..4.0);
        let mut offset = offset_mean;
        let mut out = Vec::new();
        let mut t = t0;
        let mut last: Option<LatLon> = None;
        let grid = self.cfg.interval_ms;
        let mut next_emit = t0.div_euclid(grid) * grid;
        if next_emit < t0 {
            next_emit += grid;
        }
        while t <= end && s < route.length_nm() {
            // Speed and offset evolve without the position, so only a minute that emits a
            // point, and the minute before it (whose position gives the emitted course), place
            // the vessel: the same points as placing it every minute, at a fraction of the
            // trigonometry.
            if t + MS_PER_MIN >= next_emit {
                let (c, _) = route.at(s);
                // Offset across a chord of the route, so the offset track rounds corners
                // smoothly.
                let brg = route.at(s - 3.0).0.bearing_deg(route.at(s + 3.0).0);
                let mut off = offset;
                let mut p = c.destination(brg + 90.0, off);
                while self.mask.is_land(p) && off > 0.01 {
                    off *= 0.5;
                    p = c.destination(brg + 90.0, off);
                }
                if self.mask.is_land(p) {
                    p = c;
                }
                if t >= next_emit {
                    let (sog_obs, cog) = match last {
                        Some(q) if q.distance_nm(p) > 1e-4 => (sog, q.bearing_deg(p)),
                        _ => (sog, brg),
                    };
                    out.push(TrackPoint {
                        time_ms: t,
                        lat_deg: p.lat_deg,
                        lon_deg: p.lon_deg,
                        sog_kn: sog_obs,
                        cog_deg: cog,
                        heading_deg: Some(heading_from(cog, rng)),
                    });
                    next_emit += grid;
                }
                last = Some(p);
            }
            // One minute of sailing.
            sog = (cruise_kn + 0.95 * (sog - cruise_kn) + 0.3 * n01.sample(rng)).clamp(2.0, 26.0);
            offset = (offset_mean + 0.98 * (offset - offset_mean) + 0.15 * n01.sample(rng))
                .clamp(0.1, 4.0);
            s += sog / 60.0;
            t += MS_PER_MIN;
        }
        (out, t)
    }

    /// One fishing slot: a boat working a ground near the coast for the whole window.
    fn fishing_slot(&mut self, rng: &mut StdRng, out: &mut Vec<Track>) {
        let n01 = Normal::new(0.0, 1.0).unwrap();
        let (st, cruise) = self.vessel(rng, &FISHING);
        let mmsi = self.mmsi(rng);
        let g = GROUNDS[rng.random_range(0..GROUNDS.len())];
        let home = loop {
            let p = LatLon::new(g.0, g.1)
                .destination(rng.random_range(0.0..360.0), rng.random_range(0.0..12.0));
            if !self.mask.is_land(p)
                && !self.mask.leg_touches_land(p, p.destination(0.0, 0.5), 0.25)
            {
                break p;
            }
        };
        let end = self.cfg.start_ms + (self.cfg.hours * MS_PER_H as f64) as i64;
        let grid = self.cfg.interval_ms;
        let mut t = self.cfg.start_ms;
        let mut p = home;
        let mut course: f64 = rng.random_range(0.0..360.0);
        let mut sog = cruise;
        let mut points = Vec::new();
        let mut next_emit = t.div_euclid(grid) * grid;
        if next_emit < t {
            next_emit += grid;
        }
        let mut prev = p;
        while t <= end {
            if t >= next_emit {
                let cog = if prev.distance_nm(p) > 1e-4 {
                    prev.bearing_deg(p)
                } else {
                    course
                };
                points.push(TrackPoint {
                    time_ms: t,
                    lat_deg: p.lat_deg,
                    lon_deg: p.lon_deg,
                    sog_kn: sog,
                    cog_deg: cog,
                    heading_deg: Some(heading_from(cog, rng)),
                });
                prev = p;
                next_emit += grid;
            }
            // Alternate between working slowly and moving between spots; drift back home.
            let target = if rng.random_bool(0.02) {
                cruise
            } else if rng.random_bool(0.02) {
                cruise * 0.45
            } else {
                sog
            };
            sog = (target + 0.8 * (sog - target) + 0.2 * n01.sample(rng)).clamp(1.0, 12.0);
            course += 4.0 * n01.sample(rng);
            if p.distance_nm(home) > 15.0 {
                course += 0.2 * angle_diff_deg(course, p.bearing_deg(home));
            }
            let mut next = p.destination(course, sog / 60.0);
            let mut tries = 0;
            while self.mask.is_land(next) && tries < 12 {
                course += 30.0 + rng.random_range(0.0..30.0);
                next = p.destination(course, sog / 60.0);
                tries += 1;
            }
            if !self.mask.is_land(next) {
                p = next;
            }
            course = course.rem_euclid(360.0);
            t += MS_PER_MIN;
        }
        self.push(out, mmsi, st, points);
    }
}

fn heading_from(cog: f64, rng: &mut StdRng) -> f64 {
    // Heading differs from COG by leeway and current set: a few degrees.
    ((cog + Normal::new(0.0, 2.0).unwrap().sample(rng)).rem_euclid(360.0)).round() % 360.0
}

fn pick_class(rng: &mut StdRng) -> &'static ClassFigures {
    let mut u: f64 = rng.random_range(0.0..LANE_CLASSES.iter().map(|c| c.share).sum::<f64>());
    for c in &LANE_CLASSES {
        if u < c.share {
            return c;
        }
        u -= c.share;
    }
    &LANE_CLASSES[0]
}

fn pick_gate(rng: &mut StdRng, except: Option<usize>) -> usize {
    let total: f64 = GATES
        .iter()
        .filter(|g| Some(g.0) != except)
        .map(|g| g.1)
        .sum();
    let mut u = rng.random_range(0.0..total);
    for g in GATES.iter().filter(|g| Some(g.0) != except) {
        if u < g.1 {
            return g.0;
        }
        u -= g.1;
    }
    GATES[0].0
}

/// An origin and destination whose route is long enough to be a voyage through the region.
fn pick_od(rng: &mut StdRng) -> (usize, usize) {
    loop {
        let a = pick_gate(rng, None);
        let b = pick_gate(rng, Some(a));
        if let Some(r) = shortest_route(a, b) {
            if Route::new(r).length_nm() > 60.0 {
                return (a, b);
            }
        }
    }
}

/// The most hours of traffic one generation covers (a leap year), and the most vessels: the
/// limits scenarios and plans check against before they ask for traffic.
pub const MAX_HOURS: f64 = 24.0 * 366.0;
pub const MAX_VESSELS: usize = 100_000;

/// Generates the default traffic. Same config, same tracks, bit for bit.
pub fn generate(cfg: &SynthConfig) -> Result<(Vec<Track>, TracksMeta), SynthError> {
    let region: BBox = match cfg.region.as_str() {
        "default" | "sri-lanka" | "sri_lanka" => DEFAULT_REGION,
        other => return Err(SynthError::UnknownRegion(other.to_string())),
    };
    if !(cfg.hours > 0.0 && cfg.hours <= MAX_HOURS) {
        return Err(SynthError::Invalid(format!(
            "hours must be in (0, {MAX_HOURS}], got {}",
            cfg.hours
        )));
    }
    if cfg.vessels == 0 || cfg.vessels > MAX_VESSELS {
        return Err(SynthError::Invalid(format!(
            "vessels must be in 1..={MAX_VESSELS}, got {}",
            cfg.vessels
        )));
    }
    if cfg.interval_ms < MS_PER_MIN {
        return Err(SynthError::Invalid(
            "interval must be at least 1 minute".into(),
        ));
    }
    let margin = BBox::new(
        region.lat_min_deg - 1.0,
        region.lat_max_deg + 1.0,
        region.lon_min_deg - 1.0,
        region.lon_max_deg + 1.0,
    );
    let mut g = Generator {
        cfg,
        mask: Land::embedded().mask(margin, 0.02),
        used_mmsi: Default::default(),
        next_track: 0,
    };
    let mut rng = StdRng::seed_from_u64(cfg.seed);
    let fishing = ((cfg.vessels as f64) * FISHING.share).round() as usize;
    let mut tracks = Vec::new();
    for slot in 0..cfg.vessels {
        let mut slot_rng = StdRng::seed_from_u64(rng.random::<u64>() ^ slot as u64);
        if slot < fishing {
            g.fishing_slot(&mut slot_rng, &mut tracks);
        } else {
            g.lane_slot(&mut slot_rng, &mut tracks);
        }
    }
    // Clip to the region: a voyage beyond a gate is outside the scene.
    let mut clipped = Vec::new();
    for t in tracks {
        let mut cur: Vec<TrackPoint> = Vec::new();
        for p in &t.points {
            if region.contains(LatLon::new(p.lat_deg, p.lon_deg)) {
                cur.push(*p);
            } else if !cur.is_empty() {
                clipped.push(Track {
                    points: std::mem::take(&mut cur),
                    ..t.clone()
                });
            }
        }
        if cur.len() >= 2 {
            clipped.push(Track {
                points: cur,
                ..t.clone()
            });
        }
    }
    clipped.retain(|t| t.points.len() >= 2);
    clipped.sort_by_key(|t| (t.mmsi, t.points[0].time_ms));
    for (i, t) in clipped.iter_mut().enumerate() {
        t.track_id = i as u64 + 1;
    }
    let meta = TracksMeta {
        interval_s: Some(cfg.interval_ms as f64 / 1000.0),
        source: Some(format!(
            "seaway ais synth (region {}, seed {})",
            cfg.region, cfg.seed
        )),
        ..Default::default()
    };
    Ok((clipped, meta))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_lane_is_at_sea() {
        let mask = Land::embedded().mask(BBox::new(0.0, 12.0, 74.0, 90.0), 0.02);
        for e in 0..EDGES.len() {
            let poly = edge_polyline(e);
            for w in poly.windows(2) {
                assert!(
                    !mask.leg_touches_land(w[0], w[1], 0.2),
                    "lane {} – {} crosses land",
                    NODES[EDGES[e].0].0,
                    NODES[EDGES[e].1].0
                );
            }
        }
    }

    #[test]
    fn every_gate_pair_has_a_route() {
        for a in GATES {
            for b in GATES {
                if a.0 != b.0 {
                    assert!(shortest_route(a.0, b.0).is_some());
                }
            }
        }
    }

    #[test]
    fn traffic_is_deterministic_plausible_and_never_on_land() {
        let cfg = SynthConfig {
            vessels: 60,
            hours: 12.0,
            seed: 7,
            ..Default::default()
        };
        let (a, _) = generate(&cfg).unwrap();
        let (b, _) = generate(&cfg).unwrap();
        assert_eq!(a, b, "same seed, same traffic");
        let land = Land::embedded();
        let mut on_land = 0;
        let mut n = 0;
        for t in &a {
            for w in t.points.windows(2) {
                let d = LatLon::new(w[0].lat_deg, w[0].lon_deg)
                    .distance_nm(LatLon::new(w[1].lat_deg, w[1].lon_deg));
                let kn = d / ((w[1].time_ms - w[0].time_ms) as f64 / 3.6e6);
                assert!(kn < 30.0, "implied {kn} kn");
            }
            for p in &t.points {
                n += 1;
                on_land += usize::from(land.contains(LatLon::new(p.lat_deg, p.lon_deg)));
                assert!(DEFAULT_REGION.contains(LatLon::new(p.lat_deg, p.lon_deg)));
            }
        }
        assert_eq!(on_land, 0, "{on_land} of {n} points on land");
        // About `vessels` present at any time.
        let t_mid = cfg.start_ms + 6 * MS_PER_H;
        let present = a
            .iter()
            .filter(|t| t.points[0].time_ms <= t_mid && t.points.last().unwrap().time_ms >= t_mid)
            .count();
        assert!(
            (45..=62).contains(&present),
            "{present} present at mid-window"
        );
        let other = generate(&SynthConfig {
            seed: 8,
            ..cfg.clone()
        })
        .unwrap()
        .0;
        assert_ne!(a, other);
    }

    /// Every recorded run trained on this traffic: a change to the generator (even one meant
    /// as a pure speed-up) must not move a single bit of it. FNV-1a over every point's fields.
    #[test]
    fn traffic_bits_are_pinned() {
        let cfg = SynthConfig {
            vessels: 40,
            hours: 30.0,
            seed: 3,
            ..Default::default()
        };
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |v: u64| {
            for b in v.to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
            }
        };
        for t in generate(&cfg).unwrap().0 {
            eat(t.mmsi.into());
            for p in &t.points {
                eat(p.time_ms as u64);
                for v in [p.lat_deg, p.lon_deg, p.sog_kn, p.cog_deg] {
                    eat(v.to_bits());
                }
                eat(p.heading_deg.map_or(u64::MAX, f64::to_bits));
            }
        }
        assert_eq!(h, 0x4f68_a1c6_f717_b0f3, "fingerprint {h:#018x}");
    }
}
