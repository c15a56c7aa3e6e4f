//! Traffic playback: tracks sampled onto the environment's time grid once, shared by every
//! environment copy, with a uniform-grid spatial index per frame for "who is near me".

use seaway_core::geo::{angle_diff_deg, normalize_deg, BBox, LatLon};
use seaway_core::time::UnixMs;
use seaway_core::track::Track;

/// A traffic vessel at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetShip {
    pub pos: LatLon,
    pub sog_kn: f64,
    pub cog_deg: f64,
    pub loa_m: f64,
    pub beam_m: f64,
    /// Index of its track in the source.
    pub track: u32,
}

/// Ships of one frame, bucketed by cell (compressed rows: `start[c]..start[c + 1]`).
#[derive(Debug, Clone)]
pub struct Frame {
    /// In the order of their tracks (`track` ascending), so that a vessel is found again in
    /// the frame before by binary search.
    pub ships: Vec<TargetShip>,
    start: Vec<u32>,
    order: Vec<u32>,
}

impl Frame {
    /// Where the vessel of `track` is in this frame, if it is at sea in it.
    pub fn pos_of(&self, track: u32) -> Option<LatLon> {
        self.ships
            .binary_search_by_key(&track, |t| t.track)
            .ok()
            .map(|i| self.ships[i].pos)
    }
}

/// Traffic on the grid `t0 + k · step` for k in 0..frames.
#[derive(Debug, Clone)]
pub struct TrafficFrames {
    pub t0_ms: UnixMs,
    pub step_ms: i64,
    pub frames: Vec<Frame>,
    bbox: BBox,
    cell_deg: f64,
    n_lat: usize,
    n_lon: usize,
}

/// Lengths and beams to use when a track has none (a medium cargo ship).
const DEFAULT_LOA_M: f64 = 150.0;
const DEFAULT_BEAM_M: f64 = 24.0;

impl TrafficFrames {
    /// Samples `tracks` at every step of `[t0, t0 + n_frames · step)` within `bbox`.
    pub fn build(
        tracks: &[Track],
        t0_ms: UnixMs,
        step_ms: i64,
        n_frames: usize,
        bbox: BBox,
    ) -> TrafficFrames {
        let cell_deg = 0.1;
        let n_lat = (((bbox.lat_max_deg - bbox.lat_min_deg) / cell_deg).ceil() as usize).max(1);
        let n_lon = (((bbox.lon_max_deg - bbox.lon_min_deg) / cell_deg).ceil() as usize).max(1);
        let mut frames = Vec::with_capacity(n_frames);
        for k in 0..n_frames {
            let t = t0_ms + k as i64 * step_ms;
            let mut ships = Vec::new();
            for (ti, tr) in tracks.iter().enumerate() {
                if let Some(s) = sample(tr, t) {
                    if bbox.contains(s.0) {
                        ships.push(TargetShip {
                            pos: s.0,
                            sog_kn: s.1,
                            cog_deg: s.2,
                            loa_m: tr.vessel.length_m.unwrap_or(DEFAULT_LOA_M),
                            beam_m: tr.vessel.beam_m.unwrap_or(DEFAULT_BEAM_M),
                            track: ti as u32,
                        });
                    }
                }
            }
            debug_assert!(ships.windows(2).all(|w| w[0].track < w[1].track));
            // Bucket by cell.
            let cell_of = |p: LatLon| {
                let i = (((p.lat_deg - bbox.lat_min_deg) / cell_deg) as usize).min(n_lat - 1);
                let j = (((p.lon_deg - bbox.lon_min_deg) / cell_deg) as usize).min(n_lon - 1);
                i * n_lon + j
            };
            let mut counts = vec![0u32; n_lat * n_lon + 1];
            for s in &ships {
                counts[cell_of(s.pos) + 1] += 1;
            }
            for c in 1..counts.len() {
                counts[c] += counts[c - 1];
            }
            let mut fill = counts.clone();
            let mut order = vec![0u32; ships.len()];
            for (i, s) in ships.iter().enumerate() {
                let c = cell_of(s.pos);
                order[fill[c] as usize] = i as u32;
                fill[c] += 1;
            }
            frames.push(Frame {
                ships,
                start: counts,
                order,
            });
        }
        TrafficFrames {
            t0_ms,
            step_ms,
            frames,
            bbox,
            cell_deg,
            n_lat,
            n_lon,
        }
    }

    /// The frame of step `k` (the last one beyond the end).
    pub fn frame(&self, k: usize) -> &Frame {
        &self.frames[k.min(self.frames.len() - 1)]
    }

    /// Indices of the ships of frame `k` whose cells lie within `half_nm` of `p` (a square
    /// window; callers filter exactly).
    pub fn near(&self, k: usize, p: LatLon, half_nm: f64, out: &mut Vec<u32>) {
        out.clear();
        let f = self.frame(k);
        let dlat = half_nm / 60.0;
        let dlon = half_nm / (60.0 * p.lat_deg.to_radians().cos().max(0.1));
        let i0 = ((p.lat_deg - dlat - self.bbox.lat_min_deg) / self.cell_deg)
            .floor()
            .max(0.0) as usize;
        let i1 = (((p.lat_deg + dlat - self.bbox.lat_min_deg) / self.cell_deg)
            .floor()
            .max(0.0) as usize)
            .min(self.n_lat - 1);
        let j0 = ((p.lon_deg - dlon - self.bbox.lon_min_deg) / self.cell_deg)
            .floor()
            .max(0.0) as usize;
        let j1 = (((p.lon_deg + dlon - self.bbox.lon_min_deg) / self.cell_deg)
            .floor()
            .max(0.0) as usize)
            .min(self.n_lon - 1);
        for i in i0..=i1 {
            let row = i * self.n_lon;
            let (a, b) = (f.start[row + j0] as usize, f.start[row + j1 + 1] as usize);
            out.extend_from_slice(&f.order[a..b]);
        }
    }

    /// Heap bytes held (ships and index of every frame).
    pub fn heap_bytes(&self) -> usize {
        self.frames
            .iter()
            .map(|f| {
                f.ships.capacity() * std::mem::size_of::<TargetShip>()
                    + (f.start.capacity() + f.order.capacity()) * 4
            })
            .sum::<usize>()
            + self.frames.capacity() * std::mem::size_of::<Frame>()
    }

    pub fn len(&self) -> usize {
        self.frames.len()
    }
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}

/// Position, SOG and COG of a track at time `t`, linear between its points; `None` outside it.
pub fn sample(tr: &Track, t: UnixMs) -> Option<(LatLon, f64, f64)> {
    let pts = &tr.points;
    let first = pts.first()?;
    let last = pts.last()?;
    if t < first.time_ms || t > last.time_ms {
        return None;
    }
    let k = pts.partition_point(|p| p.time_ms <= t).saturating_sub(1);
    let a = &pts[k];
    let b = pts.get(k + 1).unwrap_or(a);
    let span = (b.time_ms - a.time_ms) as f64;
    let f = if span > 0.0 {
        (t - a.time_ms) as f64 / span
    } else {
        0.0
    };
    let pos = LatLon::new(
        a.lat_deg + (b.lat_deg - a.lat_deg) * f,
        a.lon_deg + (b.lon_deg - a.lon_deg) * f,
    );
    Some((
        pos,
        a.sog_kn + (b.sog_kn - a.sog_kn) * f,
        normalize_deg(a.cog_deg + angle_diff_deg(a.cog_deg, b.cog_deg) * f),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use seaway_core::track::{TrackPoint, VesselStatic};

    fn track(lat: f64, lon0: f64, t0: i64) -> Track {
        Track {
            track_id: 1,
            mmsi: 1,
            vessel: VesselStatic {
                length_m: Some(200.0),
                beam_m: Some(30.0),
                ..Default::default()
            },
            points: (0..7)
                .map(|k| TrackPoint {
                    time_ms: t0 + k * 600_000,
                    lat_deg: lat,
                    lon_deg: lon0 + k as f64 * 0.05,
                    sog_kn: 18.0,
                    cog_deg: 90.0,
                    heading_deg: None,
                })
                .collect(),
        }
    }

    #[test]
    fn playback_interpolates_and_the_index_finds_neighbours() {
        let tracks = vec![
            track(5.5, 80.0, 0),
            track(8.0, 84.0, 0),
            track(5.52, 80.02, 1_800_000),
        ];
        let f = TrafficFrames::build(
            &tracks,
            300_000,
            600_000,
            6,
            seaway_core::land::DEFAULT_REGION,
        );
        // At 5 min the first ship is halfway between its first two points.
        let s = f.frame(0).ships.iter().find(|s| s.track == 0).unwrap();
        assert!((s.pos.lon_deg - 80.025).abs() < 1e-12);
        assert_eq!(
            f.frame(0).ships.len(),
            2,
            "the third track starts at 30 min"
        );
        assert_eq!(f.frame(3).ships.len(), 3);
        let mut out = Vec::new();
        f.near(3, LatLon::new(5.5, 80.1), 5.0, &mut out);
        let mut found: Vec<u32> = out
            .iter()
            .map(|&i| f.frame(3).ships[i as usize].track)
            .collect();
        found.sort_unstable();
        assert_eq!(found, vec![0, 2]);
    }
}
