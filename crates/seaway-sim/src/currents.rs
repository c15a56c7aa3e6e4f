//! Ocean currents: a field answers the current at a place and time.
//!
//! [`MonthlyGrid`] holds twelve monthly mean fields on a regular latitude–longitude grid. Each
//! month's field stands for the middle of that month; between two mid-months the current is
//! interpolated linearly in time, and within a month's grid bilinearly between the four nodes
//! around the point. Nodes without data (land, or cells a file leaves out) count as still water.
//!
//! The embedded default ([`MonthlyGrid::monsoon_default`]) is a documented model of the monsoon
//! currents south of Sri Lanka; real climatologies load from CSV ([`MonthlyGrid::from_csv`]).

use chrono::{Datelike, TimeZone, Utc};
use seaway_core::geo::{BBox, LatLon, MS_PER_KN};
use seaway_core::land::{Land, DEFAULT_REGION};
use seaway_core::time::UnixMs;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Eastward and northward components, m/s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Current {
    pub u_ms: f64,
    pub v_ms: f64,
}

impl Current {
    pub fn speed_kn(&self) -> f64 {
        self.u_ms.hypot(self.v_ms) / MS_PER_KN
    }
    /// Direction the current flows towards, compass degrees.
    pub fn dir_to_deg(&self) -> f64 {
        seaway_core::geo::normalize_deg(self.u_ms.atan2(self.v_ms).to_degrees())
    }
}

/// Anything that answers the current at a place and time.
pub trait CurrentField: Send + Sync {
    fn current(&self, p: LatLon, t: UnixMs) -> Current;
}

/// Still water everywhere.
pub struct NoCurrent;

impl CurrentField for NoCurrent {
    fn current(&self, _: LatLon, _: UnixMs) -> Current {
        Current::default()
    }
}

#[derive(Debug, thiserror::Error)]
pub enum CurrentsError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: line {line}: {msg}")]
    Line {
        path: String,
        line: u64,
        msg: String,
    },
    #[error("{path}: {msg}")]
    Grid { path: String, msg: String },
}

/// Twelve monthly fields on one regular grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MonthlyGrid {
    pub lat0_deg: f64,
    pub lon0_deg: f64,
    pub step_deg: f64,
    pub n_lat: usize,
    pub n_lon: usize,
    /// `[month][lat][lon]` of (u, v) in m/s, months January = 0.
    pub uv: Vec<[f32; 2]>,
    pub source: String,
}

impl MonthlyGrid {
    fn idx(&self, m: usize, i: usize, j: usize) -> usize {
        (m * self.n_lat + i) * self.n_lon + j
    }

    pub fn bbox(&self) -> BBox {
        BBox::new(
            self.lat0_deg,
            self.lat0_deg + (self.n_lat - 1) as f64 * self.step_deg,
            self.lon0_deg,
            self.lon0_deg + (self.n_lon - 1) as f64 * self.step_deg,
        )
    }

    /// Bilinear value of month `m` (0–11) at `p`; outside the grid, still water.
    pub fn at_month(&self, m: usize, p: LatLon) -> Current {
        let y = (p.lat_deg - self.lat0_deg) / self.step_deg;
        let x = (p.lon_deg - self.lon0_deg) / self.step_deg;
        if !(0.0..=(self.n_lat - 1) as f64).contains(&y)
            || !(0.0..=(self.n_lon - 1) as f64).contains(&x)
        {
            return Current::default();
        }
        let i = (y.floor() as usize).min(self.n_lat.saturating_sub(2));
        let j = (x.floor() as usize).min(self.n_lon.saturating_sub(2));
        let (fy, fx) = (y - i as f64, x - j as f64);
        let g = |ii: usize, jj: usize| {
            self.uv[self.idx(m, ii.min(self.n_lat - 1), jj.min(self.n_lon - 1))]
        };
        let (a, b, c, d) = (g(i, j), g(i, j + 1), g(i + 1, j), g(i + 1, j + 1));
        let lerp = |k: usize| {
            let bottom = f64::from(a[k]) * (1.0 - fx) + f64::from(b[k]) * fx;
            let top = f64::from(c[k]) * (1.0 - fx) + f64::from(d[k]) * fx;
            bottom * (1.0 - fy) + top * fy
        };
        Current {
            u_ms: lerp(0),
            v_ms: lerp(1),
        }
    }

    /// Loads a monthly climatology from CSV with columns `month,lat,lon,u,v` (m/s; extra
    /// columns are ignored, `.gz` is read transparently), on a regular grid. Cells the file
    /// leaves out are still water.
    pub fn from_csv(path: &Path) -> Result<MonthlyGrid, CurrentsError> {
        let p = path.display().to_string();
        let bytes = seaway_core::io::read_maybe_gzip(path).map_err(|source| CurrentsError::Io {
            path: p.clone(),
            source,
        })?;
        let rows = csv_rows(&bytes, &p)?;
        let grid_err = |msg: String| CurrentsError::Grid {
            path: p.clone(),
            msg,
        };
        let axis = |vals: Vec<f64>| grid_axis(vals, &p);
        if rows.is_empty() {
            return Err(grid_err("no rows".into()));
        }
        let (lat0, dlat, n_lat) = axis(rows.iter().map(|r| r.1).collect())?;
        let (lon0, dlon, n_lon) = axis(rows.iter().map(|r| r.2).collect())?;
        if (dlat - dlon).abs() > 1e-9 {
            return Err(grid_err(format!(
                "latitude step {dlat} differs from longitude step {dlon}"
            )));
        }
        let mut g = MonthlyGrid {
            lat0_deg: lat0,
            lon0_deg: lon0,
            step_deg: dlat,
            n_lat,
            n_lon,
            uv: vec![[0.0; 2]; 12 * n_lat * n_lon],
            source: p.clone(),
        };
        for (m, la, lo, u, v) in rows {
            let i = ((la - lat0) / dlat).round() as usize;
            let j = ((lo - lon0) / dlon).round() as usize;
            let k = g.idx(m, i, j);
            g.uv[k] = [u as f32, v as f32];
        }
        Ok(g)
    }

    /// The embedded default: a model of the monsoon currents of the sea south of Sri Lanka on
    /// a 0.25° grid over 1–11° N, 75–89° E, zero over land.
    ///
    /// - The monsoon current south of Sri Lanka runs along ~5.5° N (Gaussian profile, e-folding
    ///   width 1.6° of latitude): west-going in the north-east monsoon (the Northeast Monsoon
    ///   Current, strongest Dec–Feb, 0.4–0.45 m/s ≈ 0.8–0.9 kn, docs/design/spec.md's "0.5–1 kn in
    ///   February"), east-going in the south-west monsoon (the Southwest Monsoon Current,
    ///   strongest July, 0.6 m/s), weak in the transition months (April, October).
    /// - East of Sri Lanka (east of 81.5° E) the SMC turns north-east into the Bay of Bengal,
    ///   and in the north-east monsoon the East India Coastal Current runs south along Sri
    ///   Lanka's east coast before joining the NMC (0.3 m/s).
    /// - Off the Indian west coast the flow follows the monsoon, weakly (0.15 m/s).
    ///
    /// Monthly amplitudes (m/s, positive eastward) Jan … Dec: −0.45, −0.40, −0.25, 0.0, 0.25,
    /// 0.50, 0.60, 0.55, 0.40, 0.10, −0.20, −0.40; after Schott & McCreary (2001), "The monsoon
    /// circulation of the Indian Ocean", Prog. Oceanogr. 51, and Vinayachandran et al. (1999).
    pub fn monsoon_default() -> MonthlyGrid {
        const AMP: [f64; 12] = [
            -0.45, -0.40, -0.25, 0.0, 0.25, 0.50, 0.60, 0.55, 0.40, 0.10, -0.20, -0.40,
        ];
        let (lat0, lon0, step) = (1.0, 75.0, 0.25);
        let (n_lat, n_lon) = (41, 57);
        let land = Land::embedded();
        let mut g = MonthlyGrid {
            lat0_deg: lat0,
            lon0_deg: lon0,
            step_deg: step,
            n_lat,
            n_lon,
            uv: vec![[0.0; 2]; 12 * n_lat * n_lon],
            source: "seaway monsoon model (embedded)".into(),
        };
        for (m, &a) in AMP.iter().enumerate() {
            for i in 0..n_lat {
                for j in 0..n_lon {
                    let lat = lat0 + i as f64 * step;
                    let lon = lon0 + j as f64 * step;
                    if land.contains(LatLon::new(lat, lon)) {
                        continue;
                    }
                    let band = (-((lat - 5.5) / 1.6).powi(2)).exp();
                    let mut u = a * band;
                    let mut v = 0.0;
                    if lon > 81.5 {
                        if a > 0.0 {
                            // SMC turning north-east into the Bay of Bengal.
                            let turn = ((lon - 81.5) / 2.0).min(1.0);
                            v += a * 0.6 * turn * (-((lat - 7.0) / 2.5).powi(2)).exp();
                        } else if (6.0..=10.5).contains(&lat) && lon < 83.0 {
                            // EICC running south along Sri Lanka's east coast.
                            v += -0.3 * (a / -0.45).min(1.0);
                        }
                    }
                    if lon < 77.5 && lat > 7.0 {
                        u = 0.0;
                        v = -0.15 * a.signum() * (a.abs() / 0.6).min(1.0);
                    }
                    let k = g.idx(m, i, j);
                    g.uv[k] = [u as f32, v as f32];
                }
            }
        }
        g
    }
}

/// Middle of month `m0` (0-based) of `year`, Unix ms.
fn mid_month_ms(year: i32, m0: u32) -> UnixMs {
    let start = Utc
        .with_ymd_and_hms(year, m0 + 1, 1, 0, 0, 0)
        .single()
        .expect("valid date");
    let (ny, nm) = if m0 == 11 {
        (year + 1, 1)
    } else {
        (year, m0 + 2)
    };
    let end = Utc
        .with_ymd_and_hms(ny, nm, 1, 0, 0, 0)
        .single()
        .expect("valid date");
    (start.timestamp_millis() + end.timestamp_millis()) / 2
}

impl CurrentField for MonthlyGrid {
    /// Linear in time between the two mid-months around `t`, bilinear in space.
    fn current(&self, p: LatLon, t: UnixMs) -> Current {
        let d = chrono::DateTime::from_timestamp_millis(t).unwrap_or_default();
        let (y, m0) = (d.year(), d.month0());
        let mid = mid_month_ms(y, m0);
        // The neighbouring mid-month on the other side of t.
        let (m_a, t_a, m_b, t_b) = if t >= mid {
            let (ny, nm) = if m0 == 11 { (y + 1, 0) } else { (y, m0 + 1) };
            (m0, mid, nm, mid_month_ms(ny, nm))
        } else {
            let (py, pm) = if m0 == 0 { (y - 1, 11) } else { (y, m0 - 1) };
            (pm, mid_month_ms(py, pm), m0, mid)
        };
        let f = (t - t_a) as f64 / (t_b - t_a) as f64;
        let a = self.at_month(m_a as usize, p);
        let b = self.at_month(m_b as usize, p);
        Current {
            u_ms: a.u_ms + (b.u_ms - a.u_ms) * f,
            v_ms: a.v_ms + (b.v_ms - a.v_ms) * f,
        }
    }
}

impl MonthlyGrid {
    /// The default region's embedded field, built once.
    pub fn embedded() -> &'static MonthlyGrid {
        static G: std::sync::OnceLock<MonthlyGrid> = std::sync::OnceLock::new();
        G.get_or_init(MonthlyGrid::monsoon_default)
    }
}

/// The default region, for callers that want to check coverage.
pub const REGION: BBox = DEFAULT_REGION;

/// One row of a currents CSV: month index (0–11), lat, lon (degrees), u, v (m/s).
type GridRow = (usize, f64, f64, f64, f64);

/// The rows of a currents CSV (`p` names it in errors).
fn csv_rows(bytes: &[u8], p: &str) -> Result<Vec<GridRow>, CurrentsError> {
    let p = p.to_string();
    let mut rdr = csv::Reader::from_reader(bytes);
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| CurrentsError::Line {
            path: p.clone(),
            line: 1,
            msg: e.to_string(),
        })?
        .iter()
        .map(|h| h.trim().to_ascii_lowercase())
        .collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|h| h == n)
            .ok_or_else(|| CurrentsError::Line {
                path: p.clone(),
                line: 1,
                msg: format!("missing column `{n}` (need month, lat, lon, u, v)"),
            })
    };
    let (cm, cla, clo, cu, cv) = (
        col("month")?,
        col("lat")?,
        col("lon")?,
        col("u")?,
        col("v")?,
    );
    let mut rows = Vec::new();
    for (k, r) in rdr.records().enumerate() {
        let line = k as u64 + 2;
        let r = r.map_err(|e| CurrentsError::Line {
            path: p.clone(),
            line,
            msg: e.to_string(),
        })?;
        let num = |c: usize, name: &str| -> Result<f64, CurrentsError> {
            r.get(c)
                .and_then(|s| s.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| CurrentsError::Line {
                    path: p.clone(),
                    line,
                    msg: format!(
                        "column `{name}`: `{}` is not a number",
                        r.get(c).unwrap_or("")
                    ),
                })
        };
        let m = num(cm, "month")?;
        if !(1.0..=12.0).contains(&m) || m.fract() != 0.0 {
            return Err(CurrentsError::Line {
                path: p.clone(),
                line,
                msg: format!("column `month`: {m} is not 1–12"),
            });
        }
        rows.push((
            m as usize - 1,
            num(cla, "lat")?,
            num(clo, "lon")?,
            num(cu, "u")?,
            num(cv, "v")?,
        ));
    }
    Ok(rows)
}

/// One axis of a regular grid from its coordinates: (first, step, count); a grid may miss whole
/// rows (land), so every step must be a multiple of the first.
fn grid_axis(vals: Vec<f64>, p: &str) -> Result<(f64, f64, usize), CurrentsError> {
    let grid_err = |msg: String| CurrentsError::Grid {
        path: p.to_string(),
        msg,
    };
    let mut v = vals;
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    if v.len() < 2 {
        return Err(grid_err(
            "needs at least two latitudes and two longitudes".into(),
        ));
    }
    let step = v[1] - v[0];
    // A regular axis may miss whole rows (land): steps must be multiples of the first.
    for w in v.windows(2) {
        let k = (w[1] - w[0]) / step;
        if (k - k.round()).abs() > 1e-6 {
            return Err(grid_err(format!(
                "not a regular grid: spacing {step} then {}",
                w[1] - w[0]
            )));
        }
    }
    Ok((
        v[0],
        step,
        ((v[v.len() - 1] - v[0]) / step).round() as usize + 1,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use seaway_core::time::parse_utc_ms;

    /// A 2 × 2 grid with known corner values in January and February.
    fn tiny() -> MonthlyGrid {
        let mut g = MonthlyGrid {
            lat0_deg: 0.0,
            lon0_deg: 0.0,
            step_deg: 1.0,
            n_lat: 2,
            n_lon: 2,
            uv: vec![[0.0; 2]; 48],
            source: "test".into(),
        };
        // January: u = 0, 1 (bottom row), 2, 3 (top row); v = 0.
        for (k, u) in [0.0, 1.0, 2.0, 3.0].iter().enumerate() {
            g.uv[k] = [*u, 0.0];
        }
        // February: everything 10 greater.
        for (k, u) in [10.0, 11.0, 12.0, 13.0].iter().enumerate() {
            g.uv[4 + k] = [*u, -1.0];
        }
        g
    }

    #[test]
    fn bilinear_between_four_nodes() {
        let g = tiny();
        // At (0.25 N, 0.5 E): bottom 0.5, top 2.5, a quarter up: 1.0.
        let c = g.at_month(0, LatLon::new(0.25, 0.5));
        assert!((c.u_ms - 1.0).abs() < 1e-12);
        assert_eq!(
            g.at_month(0, LatLon::new(5.0, 0.5)),
            Current::default(),
            "outside: still water"
        );
    }

    #[test]
    fn linear_between_two_mid_months() {
        let g = tiny();
        let p = LatLon::new(0.25, 0.5);
        // Mid-January (Jan 16 12:00) gives January's field, mid-February (Feb 15 00:00, 2024)
        // February's, and halfway between the mean of the two.
        let jan = parse_utc_ms("2024-01-16T12:00:00Z").unwrap();
        let feb = parse_utc_ms("2024-02-15T12:00:00Z").unwrap();
        assert!((g.current(p, jan).u_ms - 1.0).abs() < 1e-9);
        assert!((g.current(p, feb).u_ms - 11.0).abs() < 1e-9);
        let half = g.current(p, (jan + feb) / 2);
        assert!((half.u_ms - 6.0).abs() < 1e-9);
        assert!((half.v_ms + 0.5).abs() < 1e-9);
    }

    #[test]
    fn february_monsoon_current_runs_west_at_half_to_one_knot() {
        let g = MonthlyGrid::embedded();
        let t = parse_utc_ms("2024-02-08T00:00:00Z").unwrap();
        let c = g.current(LatLon::new(5.6, 80.5), t);
        assert!(
            (200.0..340.0).contains(&c.dir_to_deg()),
            "flows west-ish: {}",
            c.dir_to_deg()
        );
        assert!((0.5..=1.0).contains(&c.speed_kn()), "{} kn", c.speed_kn());
        let july = g.current(
            LatLon::new(5.6, 80.5),
            parse_utc_ms("2024-07-15T00:00:00Z").unwrap(),
        );
        assert!(july.u_ms > 0.4, "SW monsoon current runs east");
        assert_eq!(
            g.current(LatLon::new(7.5, 80.7), t),
            Current::default(),
            "no current on land"
        );
    }
}
