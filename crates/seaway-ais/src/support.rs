//! Where traffic sails: a raster of the water that a set of tracks covers, widened by a margin.
//!
//! The diffusion model's sampler keeps generated trajectories inside it (as it keeps them off
//! land): real ships keep to lanes and approaches, and a trajectory that wanders into water no
//! training ship crossed is implausible traffic however good its speeds and turns are. The margin
//! keeps room for new tracks: a trajectory may run anywhere within `margin_nm` of training
//! traffic, so samples are not held to the training tracks themselves.

use seaway_core::geo::{BBox, LatLon};
use seaway_core::track::Track;

pub struct LaneSupport {
    bbox: BBox,
    cell_lat_deg: f64,
    cell_lon_deg: f64,
    rows: usize,
    cols: usize,
    cells: Vec<bool>,
}

impl LaneSupport {
    /// The cells of `cell_nm` that `tracks` pass through (points and the legs between them),
    /// then every cell within `margin_nm` of one of them north–south and east–west. `None`
    /// without points.
    pub fn from_tracks(tracks: &[Track], cell_nm: f64, margin_nm: f64) -> Option<LaneSupport> {
        let mut b = BBox::empty();
        for p in tracks.iter().flat_map(|t| &t.points) {
            b.extend(LatLon::new(p.lat_deg, p.lon_deg));
        }
        let sizes_ok =
            cell_nm.is_finite() && cell_nm > 0.0 && margin_nm.is_finite() && margin_nm >= 0.0;
        if b.is_empty() || !sizes_ok {
            return None;
        }
        let mid = (0.5 * (b.lat_min_deg + b.lat_max_deg))
            .to_radians()
            .cos()
            .max(0.05);
        // Coarser cells where the tracks span an ocean: at most ~50 million cells.
        let area_nm2 = (b.lat_max_deg - b.lat_min_deg + 1.0)
            * 60.0
            * (b.lon_max_deg - b.lon_min_deg + 1.0)
            * 60.0
            * mid;
        let cell_nm = cell_nm.max((area_nm2 / 5e7).sqrt());
        let cell_lat_deg = cell_nm / 60.0;
        let cell_lon_deg = cell_lat_deg / mid;
        let pad = margin_nm / 60.0 + cell_lat_deg;
        let bbox = BBox::new(
            b.lat_min_deg - pad,
            b.lat_max_deg + pad,
            b.lon_min_deg - pad / mid,
            b.lon_max_deg + pad / mid,
        );
        let rows = ((bbox.lat_max_deg - bbox.lat_min_deg) / cell_lat_deg).ceil() as usize + 1;
        let cols = ((bbox.lon_max_deg - bbox.lon_min_deg) / cell_lon_deg).ceil() as usize + 1;
        let mut s = LaneSupport {
            bbox,
            cell_lat_deg,
            cell_lon_deg,
            rows,
            cols,
            cells: vec![false; rows * cols],
        };
        for t in tracks {
            for w in t.points.windows(2) {
                let (a, c) = (
                    LatLon::new(w[0].lat_deg, w[0].lon_deg),
                    LatLon::new(w[1].lat_deg, w[1].lon_deg),
                );
                // Half a cell between samples along the leg: no cell it crosses is skipped.
                let k = (a.distance_nm(c) / (0.5 * cell_nm)).ceil().min(10_000.0) as usize;
                for i in 0..=k {
                    let f = if k == 0 { 0.0 } else { i as f64 / k as f64 };
                    s.mark(
                        a.lat_deg + f * (c.lat_deg - a.lat_deg),
                        a.lon_deg + f * (c.lon_deg - a.lon_deg),
                    );
                }
            }
            if let Some(p) = t.points.first() {
                s.mark(p.lat_deg, p.lon_deg);
            }
        }
        s.dilate((margin_nm / cell_nm).round() as usize);
        Some(s)
    }

    fn index(&self, lat: f64, lon: f64) -> Option<usize> {
        let r = (lat - self.bbox.lat_min_deg) / self.cell_lat_deg;
        let c = (lon - self.bbox.lon_min_deg) / self.cell_lon_deg;
        (r >= 0.0 && c >= 0.0 && (r as usize) < self.rows && (c as usize) < self.cols)
            .then(|| r as usize * self.cols + c as usize)
    }

    fn mark(&mut self, lat: f64, lon: f64) {
        if let Some(i) = self.index(lat, lon) {
            self.cells[i] = true;
        }
    }

    /// Square dilation by `r` cells, one axis after the other.
    fn dilate(&mut self, r: usize) {
        if r == 0 {
            return;
        }
        let (rows, cols) = (self.rows, self.cols);
        let mut across = vec![false; rows * cols];
        dilate_lines(&self.cells, &mut across, rows, cols, r, |row, k| {
            row * cols + k
        });
        let mut out = vec![false; rows * cols];
        dilate_lines(&across, &mut out, cols, rows, r, |col, k| k * cols + col);
        self.cells = out;
    }

    /// Whether (lat, lon) lies in the support.
    pub fn contains(&self, lat: f64, lon: f64) -> bool {
        self.index(lat, lon).is_some_and(|i| self.cells[i])
    }

    /// The fraction of the raster's cells in the support (how much of the area traffic uses).
    pub fn coverage(&self) -> f64 {
        self.cells.iter().filter(|&&c| c).count() as f64 / self.cells.len() as f64
    }
}

/// Along each of `lines` lines of `n` cells (cell `k` of line `l` at `at(l, k)`), marks in `out`
/// every cell within `r` of a cell set in `src`: the distance to the last set cell, sweeping
/// forward and then backward.
fn dilate_lines(
    src: &[bool],
    out: &mut [bool],
    lines: usize,
    n: usize,
    r: usize,
    at: impl Fn(usize, usize) -> usize,
) {
    for line in 0..lines {
        let mut last: Option<usize> = None;
        for k in 0..n {
            if src[at(line, k)] {
                last = Some(k);
            }
            if last.is_some_and(|l| k - l <= r) {
                out[at(line, k)] = true;
            }
        }
        last = None;
        for k in (0..n).rev() {
            if src[at(line, k)] {
                last = Some(k);
            }
            if last.is_some_and(|l| l - k <= r) {
                out[at(line, k)] = true;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use seaway_core::track::TrackPoint;

    fn track(points: &[(f64, f64)]) -> Track {
        Track {
            track_id: 1,
            mmsi: 1,
            vessel: Default::default(),
            points: points
                .iter()
                .enumerate()
                .map(|(i, &(lat, lon))| TrackPoint {
                    time_ms: i as i64 * 600_000,
                    lat_deg: lat,
                    lon_deg: lon,
                    sog_kn: 10.0,
                    cog_deg: 90.0,
                    heading_deg: None,
                })
                .collect(),
        }
    }

    /// A lane along the equator from 0° to 1° E with fixes 0.5° apart: the water between the
    /// fixes is in, water within the margin is in, water beyond it is out.
    #[test]
    fn support_covers_legs_and_margin_only() {
        let s = LaneSupport::from_tracks(&[track(&[(0.0, 0.0), (0.0, 0.5), (0.0, 1.0)])], 1.0, 3.0)
            .unwrap();
        assert!(s.contains(0.0, 0.25) && s.contains(0.0, 0.75));
        // 2 nm north of the lane: inside the 3 nm margin; 6 nm north: outside.
        assert!(s.contains(2.0 / 60.0, 0.4));
        assert!(!s.contains(6.0 / 60.0, 0.4));
        // East of the lane's end, beyond the margin, and far away.
        assert!(!s.contains(0.0, 1.0 + 6.0 / 60.0));
        assert!(!s.contains(10.0, 10.0));
        let wide = LaneSupport::from_tracks(&[track(&[(0.0, 0.0), (0.0, 1.0)])], 1.0, 8.0).unwrap();
        assert!(wide.contains(6.0 / 60.0, 0.4));
        assert!(LaneSupport::from_tracks(&[], 1.0, 3.0).is_none());
    }
}
