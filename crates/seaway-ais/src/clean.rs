//! Cleaning, segmentation and resampling (docs/design/spec.md section 2).
//!
//! Fixes arrive in any order from any number of files; [`TrackBuilder`] keeps them per vessel in
//! a compact 24-byte form, sorts and de-duplicates them as they accumulate (so memory follows the
//! distinct fixes kept, not the input size), and [`TrackBuilder::finish`] turns each vessel's
//! fixes into tracks: impossible values and speed spikes out, split at gaps and port stays,
//! resampled along the great circle at a fixed interval, static data joined by MMSI.

use rayon::prelude::*;
use seaway_core::geo::{angle_diff_deg, normalize_deg, LatLon};
use seaway_core::time::{UnixMs, MS_PER_MIN};
use seaway_core::track::{Track, TrackPoint, VesselStatic};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};

/// A position report as read, before cleaning. Optional fields are `None` when the source
/// had no value or sent the "not available" sentinel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawFix {
    pub mmsi: u32,
    pub time_ms: UnixMs,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub sog_kn: Option<f64>,
    pub cog_deg: Option<f64>,
    pub heading_deg: Option<f64>,
    pub status: Option<u8>,
}

impl RawFix {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mmsi: u32,
        time_ms: UnixMs,
        lat_deg: f64,
        lon_deg: f64,
        sog_kn: Option<f64>,
        cog_deg: Option<f64>,
        heading_deg: Option<f64>,
        status: Option<u8>,
    ) -> Self {
        Self {
            mmsi,
            time_ms,
            lat_deg,
            lon_deg,
            sog_kn,
            cog_deg,
            heading_deg,
            status,
        }
    }
}

/// Cleaning parameters; every default is docs/design/spec.md's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CleanConfig {
    /// Resampling interval.
    pub interval_ms: i64,
    /// A track ends where two fixes are further apart in time than this.
    pub gap_ms: i64,
    /// Fixes implying more than this speed from their neighbours are dropped.
    pub max_speed_kn: f64,
    /// Below this speed over ground a vessel counts as stopped.
    pub stop_speed_kn: f64,
    /// A stop at least this long is a port stay: its fixes are dropped and the track split.
    pub port_stay_ms: i64,
    /// Tracks with fewer resampled points are dropped.
    pub min_points: usize,
}

impl Default for CleanConfig {
    fn default() -> Self {
        Self {
            interval_ms: 10 * MS_PER_MIN,
            gap_ms: 30 * MS_PER_MIN,
            max_speed_kn: 50.0,
            stop_speed_kn: 0.5,
            port_stay_ms: 30 * MS_PER_MIN,
            min_points: 2,
        }
    }
}

/// Reasons a fix was dropped by cleaning; stable names for the JSON summary.
pub const POSITION_UNAVAILABLE: &str = "position_unavailable";
pub const INVALID_POSITION: &str = "invalid_position";
pub const INVALID_MMSI: &str = "invalid_mmsi";
pub const NO_TIMESTAMP: &str = "no_timestamp";
pub const DUPLICATE: &str = "duplicate";
pub const SPEED_JUMP: &str = "speed_jump";
pub const PORT_STAY: &str = "port_stay";
pub const SHORT_TRACK: &str = "short_track";

const NA16: u16 = u16::MAX;
const E7: f64 = 600_000.0; // AIS native resolution: 1/10,000 minute

/// 24 bytes per fix: positions at AIS resolution, speeds and angles in tenths.
#[derive(Debug, Clone, Copy)]
struct Fix {
    t: i64,
    lat: i32,
    lon: i32,
    sog: u16,
    cog: u16,
    hdg: u16,
    status: u8,
}

impl Fix {
    fn pos(&self) -> LatLon {
        LatLon::new(f64::from(self.lat) / E7, f64::from(self.lon) / E7)
    }
    fn sog(&self) -> Option<f64> {
        (self.sog != NA16).then(|| f64::from(self.sog) / 10.0)
    }
    fn cog(&self) -> Option<f64> {
        (self.cog != NA16).then(|| f64::from(self.cog) / 10.0)
    }
    fn hdg(&self) -> Option<f64> {
        (self.hdg != NA16).then(|| f64::from(self.hdg))
    }
    fn stopped(&self, stop_kn: f64) -> bool {
        // Moored (5) and at anchor (1) count as stopped whatever the speed says.
        matches!(self.status, 1 | 5) || self.sog().is_some_and(|s| s < stop_kn)
    }
}

#[derive(Default)]
struct VesselFixes {
    fixes: Vec<Fix>,
    compacted: usize,
}

impl VesselFixes {
    /// Sorts by time and drops fixes repeating a time (to the second) already held.
    fn compact(&mut self) -> u64 {
        self.fixes.sort_by_key(|f| f.t);
        let before = self.fixes.len();
        self.fixes.dedup_by(|b, a| b.t / 1000 == a.t / 1000);
        self.compacted = self.fixes.len();
        (before - self.fixes.len()) as u64
    }
}

/// What cleaning did, fix by fix.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CleanStats {
    pub fixes_in: u64,
    pub fixes_kept: u64,
    pub rejected: BTreeMap<String, u64>,
    pub tracks_dropped_short: u64,
}

/// Collects fixes and static data; see the module docs.
pub struct TrackBuilder {
    cfg: CleanConfig,
    vessels: HashMap<u32, VesselFixes>,
    statics: HashMap<u32, VesselStatic>,
    rejected: BTreeMap<&'static str, u64>,
    fixes_in: u64,
}

impl TrackBuilder {
    pub fn new(cfg: CleanConfig) -> Self {
        Self {
            cfg,
            vessels: HashMap::new(),
            statics: HashMap::new(),
            rejected: BTreeMap::new(),
            fixes_in: 0,
        }
    }

    pub fn reject(&mut self, reason: &'static str) {
        *self.rejected.entry(reason).or_default() += 1;
    }

    /// Adds one fix; impossible and unavailable values are counted and dropped here.
    pub fn push(&mut self, f: RawFix) {
        self.fixes_in += 1;
        if f.mmsi == 0 || f.mmsi >= 1_000_000_000 {
            return self.reject(INVALID_MMSI);
        }
        if (f.lat_deg - 91.0).abs() < 1e-6 || (f.lon_deg - 181.0).abs() < 1e-6 {
            return self.reject(POSITION_UNAVAILABLE);
        }
        let valid =
            LatLon::new(f.lat_deg, f.lon_deg).is_valid() && !(f.lat_deg == 0.0 && f.lon_deg == 0.0);
        if !valid {
            return self.reject(INVALID_POSITION);
        }
        let tenth = |v: Option<f64>, max: f64| match v {
            Some(x) if (0.0..max).contains(&x) => (x * 10.0).round() as u16,
            _ => NA16,
        };
        let fix = Fix {
            t: f.time_ms,
            lat: (f.lat_deg * E7).round() as i32,
            lon: (f.lon_deg * E7).round() as i32,
            sog: tenth(f.sog_kn, 102.2),
            cog: tenth(f.cog_deg, 360.0),
            hdg: match f.heading_deg {
                Some(h) if (0.0..360.0).contains(&h) => h.round() as u16 % 360,
                _ => NA16,
            },
            status: f.status.unwrap_or(15),
        };
        let v = self.vessels.entry(f.mmsi).or_default();
        v.fixes.push(fix);
        if v.fixes.len() >= 1024 && v.fixes.len() >= 2 * v.compacted {
            let dups = v.compact();
            *self.rejected.entry(DUPLICATE).or_default() += dups;
        }
    }

    /// Merges static data for a vessel (later reports win field by field).
    pub fn push_static(&mut self, mmsi: u32, st: &VesselStatic) {
        self.statics.entry(mmsi).or_default().merge_from(st);
    }

    pub fn vessels_seen(&self) -> usize {
        self.vessels.len()
    }

    /// Cleans, segments and resamples every vessel. Tracks come sorted by MMSI then time, with
    /// ids from 1, so the same input always gives the same output.
    pub fn finish(mut self) -> (Vec<Track>, CleanStats) {
        let mut mmsis: Vec<u32> = self.vessels.keys().copied().collect();
        mmsis.sort_unstable();
        let cfg = &self.cfg;
        let mut vessels = std::mem::take(&mut self.vessels);
        let work: Vec<(u32, VesselFixes)> = mmsis
            .iter()
            .map(|m| (*m, vessels.remove(m).unwrap()))
            .collect();
        let results: Vec<(u32, Vec<Vec<TrackPoint>>, LocalStats)> = work
            .into_par_iter()
            .map(|(mmsi, mut v)| {
                let mut st = LocalStats {
                    duplicates: v.compact(),
                    ..Default::default()
                };
                let segs = clean_vessel(&v.fixes, cfg, &mut st);
                (mmsi, segs, st)
            })
            .collect();
        let mut stats = CleanStats {
            fixes_in: self.fixes_in,
            ..Default::default()
        };
        let mut tracks = Vec::new();
        for (mmsi, segs, st) in results {
            *self.rejected.entry(DUPLICATE).or_default() += st.duplicates;
            *self.rejected.entry(SPEED_JUMP).or_default() += st.speed_jumps;
            *self.rejected.entry(PORT_STAY).or_default() += st.port_stay;
            *self.rejected.entry(SHORT_TRACK).or_default() += st.short_fixes;
            stats.tracks_dropped_short += st.short_tracks;
            stats.fixes_kept += st.kept;
            let vessel = self.statics.get(&mmsi).cloned().unwrap_or_default();
            for points in segs {
                tracks.push(Track {
                    track_id: tracks.len() as u64 + 1,
                    mmsi,
                    vessel: vessel.clone(),
                    points,
                });
            }
        }
        stats.rejected = self
            .rejected
            .iter()
            .filter(|(_, n)| **n > 0)
            .map(|(k, n)| (k.to_string(), *n))
            .collect();
        (tracks, stats)
    }
}

#[derive(Default)]
struct LocalStats {
    duplicates: u64,
    speed_jumps: u64,
    port_stay: u64,
    short_fixes: u64,
    short_tracks: u64,
    kept: u64,
}

fn implied_kn(a: &Fix, b: &Fix) -> f64 {
    let dt_h = ((b.t - a.t).abs() as f64 / 1000.0).max(1.0) / 3600.0;
    a.pos().distance_nm(b.pos()) / dt_h
}

/// Splits one vessel's sorted, de-duplicated fixes into resampled tracks.
fn clean_vessel(fixes: &[Fix], cfg: &CleanConfig, st: &mut LocalStats) -> Vec<Vec<TrackPoint>> {
    // 1. Speed spikes out; a jump that persists starts a new segment instead.
    let mut segments: Vec<Vec<Fix>> = Vec::new();
    let mut cur: Vec<Fix> = Vec::new();
    for (i, f) in fixes.iter().enumerate() {
        let Some(last) = cur.last() else {
            cur.push(*f);
            continue;
        };
        if f.t - last.t > cfg.gap_ms {
            segments.push(std::mem::take(&mut cur));
            cur.push(*f);
            continue;
        }
        if implied_kn(last, f) <= cfg.max_speed_kn {
            cur.push(*f);
            continue;
        }
        let next_ok = fixes
            .get(i + 1)
            .is_some_and(|n| n.t - last.t <= cfg.gap_ms && implied_kn(last, n) <= cfg.max_speed_kn);
        if next_ok || cur.len() > 1 && fixes.get(i + 1).is_none() {
            st.speed_jumps += 1; // a spike: this fix alone is wrong
        } else if cur.len() == 1 {
            st.speed_jumps += 1; // the lone previous fix was the outlier
            cur.clear();
            cur.push(*f);
        } else {
            segments.push(std::mem::take(&mut cur));
            cur.push(*f);
        }
    }
    if !cur.is_empty() {
        segments.push(cur);
    }
    // 2. Port stays out: runs of stopped fixes lasting at least `port_stay_ms`.
    let mut moving: Vec<Vec<Fix>> = Vec::new();
    for seg in segments {
        let mut part: Vec<Fix> = Vec::new();
        let mut i = 0;
        while i < seg.len() {
            if seg[i].stopped(cfg.stop_speed_kn) {
                let mut j = i;
                while j + 1 < seg.len() && seg[j + 1].stopped(cfg.stop_speed_kn) {
                    j += 1;
                }
                if seg[j].t - seg[i].t >= cfg.port_stay_ms {
                    st.port_stay += (j - i + 1) as u64;
                    if !part.is_empty() {
                        moving.push(std::mem::take(&mut part));
                    }
                    i = j + 1;
                    continue;
                }
            }
            part.push(seg[i]);
            i += 1;
        }
        if !part.is_empty() {
            moving.push(part);
        }
    }
    // 3. Resample each part; short ones out.
    let mut out = Vec::new();
    for part in moving {
        let pts = resample(&part, cfg.interval_ms);
        if pts.len() < cfg.min_points.max(1) {
            st.short_fixes += part.len() as u64;
            st.short_tracks += 1;
        } else {
            st.kept += part.len() as u64;
            out.push(pts);
        }
    }
    out
}

fn lerp_angle(a: f64, b: f64, f: f64) -> f64 {
    normalize_deg(a + angle_diff_deg(a, b) * f)
}

/// Resamples sorted fixes onto the grid of multiples of `interval_ms` (UTC-aligned), along the
/// great circle between the fixes that bracket each grid time.
fn resample(fixes: &[Fix], interval_ms: i64) -> Vec<TrackPoint> {
    let (Some(first), Some(last)) = (fixes.first(), fixes.last()) else {
        return Vec::new();
    };
    let mut t = first.t.div_euclid(interval_ms) * interval_ms;
    if t < first.t {
        t += interval_ms;
    }
    let mut out = Vec::new();
    let mut k = 0; // fixes[k].t <= t < fixes[k+1].t
    let mut prev_cog: Option<f64> = None;
    while t <= last.t {
        while k + 1 < fixes.len() && fixes[k + 1].t <= t {
            k += 1;
        }
        let a = &fixes[k];
        let b = fixes.get(k + 1).unwrap_or(a);
        let span = (b.t - a.t) as f64;
        let f = if span > 0.0 {
            (t - a.t) as f64 / span
        } else {
            0.0
        };
        let (pa, pb) = (a.pos(), b.pos());
        let pos = pa.interpolate(pb, f);
        let derived_kn = if span > 0.0 {
            pa.distance_nm(pb) / (span / 3.6e6)
        } else {
            0.0
        };
        let sog = match (a.sog(), b.sog()) {
            (Some(x), Some(y)) => x + (y - x) * f,
            (Some(x), None) if span == 0.0 => x,
            _ => derived_kn,
        };
        let moved = pa.distance_nm(pb) > 0.005;
        let cog = match (a.cog(), b.cog()) {
            (Some(x), Some(y)) => lerp_angle(x, y, f),
            _ if moved => pa.bearing_deg(pb),
            (Some(x), None) => x,
            _ => prev_cog.unwrap_or(0.0),
        };
        prev_cog = Some(cog);
        let heading = match (a.hdg(), b.hdg()) {
            (Some(x), Some(y)) => Some(lerp_angle(x, y, f).round() % 360.0),
            (Some(x), None) if span == 0.0 => Some(x),
            _ => None,
        };
        out.push(TrackPoint {
            time_ms: t,
            lat_deg: pos.lat_deg,
            lon_deg: pos.lon_deg,
            sog_kn: sog,
            cog_deg: cog,
            heading_deg: heading,
        });
        t += interval_ms;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fix(t_min: f64, lat: f64, lon: f64, sog: Option<f64>) -> RawFix {
        RawFix::new(
            219_000_001,
            (t_min * 60_000.0) as i64,
            lat,
            lon,
            sog,
            None,
            None,
            None,
        )
    }

    /// A ship at 12 kn due east along the equator: 0.2 nm per minute.
    fn eastbound(minutes: usize) -> Vec<RawFix> {
        let deg_per_min =
            0.2 / (seaway_core::geo::EARTH_RADIUS_NM.to_radians() * 0.5f64.to_radians().cos());
        (0..minutes)
            .map(|m| fix(m as f64, 0.5, 80.0 + m as f64 * deg_per_min, Some(12.0)))
            .collect()
    }

    #[test]
    fn resamples_a_straight_track_at_the_interval() {
        let mut b = TrackBuilder::new(CleanConfig {
            interval_ms: 10 * MS_PER_MIN,
            ..Default::default()
        });
        for f in eastbound(61) {
            b.push(f);
        }
        let (tracks, stats) = b.finish();
        assert_eq!(tracks.len(), 1);
        let t = &tracks[0];
        assert_eq!(t.points.len(), 7, "0, 10, …, 60 minutes");
        for w in t.points.windows(2) {
            assert_eq!(w[1].time_ms - w[0].time_ms, 600_000);
            let d = LatLon::new(w[0].lat_deg, w[0].lon_deg)
                .distance_nm(LatLon::new(w[1].lat_deg, w[1].lon_deg));
            assert!((d - 2.0).abs() < 0.01, "12 kn for 10 min is 2 nm, got {d}");
        }
        assert!(
            (t.points[3].cog_deg - 90.0).abs() < 0.1,
            "COG derived east: {}",
            t.points[3].cog_deg
        );
        assert_eq!(stats.fixes_kept, 61);
    }

    #[test]
    fn spikes_duplicates_sentinels_and_gaps() {
        let mut b = TrackBuilder::new(CleanConfig {
            interval_ms: MS_PER_MIN,
            ..Default::default()
        });
        let mut fixes = eastbound(30);
        fixes[10].lat_deg += 0.5; // 30 nm off in a minute: a spike
        let dup = fixes[5];
        fixes.push(dup);
        fixes.push(fix(3.5, 91.0, 181.0, None));
        fixes.push(fix(3.7, 95.0, 80.0, None));
        // After a 40-minute gap the vessel shows up again: a second track.
        for f in eastbound(10) {
            let mut g = f;
            g.time_ms += 70 * MS_PER_MIN;
            fixes.push(g);
        }
        fixes.reverse(); // order of arrival does not matter
        for f in fixes {
            b.push(f);
        }
        let (tracks, stats) = b.finish();
        assert_eq!(tracks.len(), 2);
        assert_eq!(stats.rejected[SPEED_JUMP], 1);
        assert_eq!(stats.rejected[DUPLICATE], 1);
        assert_eq!(stats.rejected[POSITION_UNAVAILABLE], 1);
        assert_eq!(stats.rejected[INVALID_POSITION], 1);
        assert_eq!(tracks[0].points.len(), 30);
        assert!(tracks
            .iter()
            .all(|t| t.points.iter().all(|p| p.lat_deg < 0.6)));
    }

    #[test]
    fn a_port_stay_splits_and_is_dropped() {
        let mut b = TrackBuilder::new(CleanConfig {
            interval_ms: MS_PER_MIN,
            ..Default::default()
        });
        let mut fixes = eastbound(20);
        let moored = fixes[19];
        for m in 20..80 {
            let mut f = moored;
            f.time_ms = m * MS_PER_MIN;
            f.sog_kn = Some(0.0);
            fixes.push(f);
        }
        for f in fixes {
            b.push(f);
        }
        let (tracks, stats) = b.finish();
        assert_eq!(tracks.len(), 1);
        assert_eq!(stats.rejected[PORT_STAY], 60);
    }
}
