//! How plausible a set of tracks is against real ones (docs/design/spec.md section 4): Jensen–Shannon
//! divergences of SOG, step length and turn angle, of the spatial density on a grid, the
//! fraction of points on land, and the nearest-neighbour distance to training tracks (copies
//! sit at zero). Also the two baselines generated tracks are judged beside: a fitted Gaussian
//! random walk and replayed training windows.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use seaway_core::geo::{angle_diff_deg, BBox, LatLon};
use seaway_core::land::LandMask;
use seaway_core::stats::mean_std;
use seaway_core::track::{Track, TrackPoint};
use serde::Serialize;

/// The measures of one source of tracks against the reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Quality {
    pub tracks: usize,
    pub jsd_sog: f64,
    pub jsd_step: f64,
    pub jsd_turn: f64,
    pub jsd_density: f64,
    /// `None` when no land covers the tracks' area.
    pub land_fraction: Option<f64>,
    /// Mean over tracks of the distance (nm, mean over points) to the nearest training track
    /// window of the same length; `None` without training tracks.
    pub nn_dist_nm: Option<f64>,
}

/// Per-point and per-step samples of a set of tracks.
struct Samples {
    sog: Vec<f64>,
    step_nm: Vec<f64>,
    turn_deg: Vec<f64>,
    points: Vec<LatLon>,
}

fn samples(tracks: &[Track]) -> Samples {
    let mut s = Samples {
        sog: Vec::new(),
        step_nm: Vec::new(),
        turn_deg: Vec::new(),
        points: Vec::new(),
    };
    for t in tracks {
        let pts: Vec<LatLon> = t
            .points
            .iter()
            .map(|p| LatLon::new(p.lat_deg, p.lon_deg))
            .collect();
        s.sog.extend(t.points.iter().map(|p| p.sog_kn));
        let mut prev_bearing: Option<f64> = None;
        for w in pts.windows(2) {
            let d = w[0].distance_nm(w[1]);
            s.step_nm.push(d);
            // Turns only where the ship moved: a stationary step has no bearing.
            if d > 0.01 {
                let b = w[0].bearing_deg(w[1]);
                if let Some(pb) = prev_bearing {
                    s.turn_deg.push(angle_diff_deg(pb, b));
                }
                prev_bearing = Some(b);
            }
        }
        s.points.extend(pts);
    }
    s
}

fn histogram(xs: &[f64], lo: f64, hi: f64, bins: usize) -> Vec<f64> {
    let mut h = vec![0.0; bins];
    for &x in xs {
        if !x.is_finite() {
            continue;
        }
        let k = (((x - lo) / (hi - lo)) * bins as f64).floor();
        let k = (k.max(0.0) as usize).min(bins - 1);
        h[k] += 1.0;
    }
    h
}

/// Jensen–Shannon divergence (base 2, in [0, 1]) of two histograms (counts).
pub fn jsd(p: &[f64], q: &[f64]) -> f64 {
    let (sp, sq) = (p.iter().sum::<f64>(), q.iter().sum::<f64>());
    if sp == 0.0 || sq == 0.0 {
        return 1.0;
    }
    let mut d = 0.0;
    for (a, b) in p.iter().zip(q) {
        let (a, b) = (a / sp, b / sq);
        let m = (a + b) / 2.0;
        if a > 0.0 {
            d += 0.5 * a * (a / m).log2();
        }
        if b > 0.0 {
            d += 0.5 * b * (b / m).log2();
        }
    }
    d.clamp(0.0, 1.0)
}

fn bbox_of(points: &[LatLon]) -> BBox {
    let mut b = BBox::empty();
    for p in points {
        b.extend(*p);
    }
    b
}

/// Mean point-by-point distance (nm) between two equal-length tracks, flat-earth at their
/// latitude (windows are a few tens of nm across).
fn track_dist(a: &[TrackPoint], b: &[TrackPoint]) -> f64 {
    let n = a.len().min(b.len()).max(1);
    let c = a[0].lat_deg.to_radians().cos();
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            let dy = (p.lat_deg - q.lat_deg) * 60.0;
            let dx = (p.lon_deg - q.lon_deg) * 60.0 * c;
            (dx * dx + dy * dy).sqrt()
        })
        .sum::<f64>()
        / n as f64
}

/// Every window of `len` points (every `stride`) of the tracks.
pub fn cut_windows(tracks: &[Track], len: usize, stride: usize) -> Vec<Track> {
    let mut out = Vec::new();
    for t in tracks {
        let mut s = 0;
        while s + len <= t.points.len() {
            out.push(Track {
                track_id: out.len() as u64,
                mmsi: t.mmsi,
                vessel: t.vessel.clone(),
                points: t.points[s..s + len].to_vec(),
            });
            s += stride.max(1);
        }
    }
    out
}

/// Mean over `tracks` of the distance to the nearest of `train` (equal-length windows).
pub fn nn_distance_nm(tracks: &[Track], train: &[Track]) -> Option<f64> {
    let (sum, _) = nearest_sum_nm(tracks, train, false)?;
    Some(sum / tracks.len() as f64)
}

/// Mean over `queries` (training windows) of the distance to the nearest of `train` (windows of
/// the same set) that belongs to another vessel (by MMSI): how far a vessel outside the set
/// would lie from it, measured on the training set alone. `None` with fewer than two vessels.
pub fn leave_one_vessel_out_nn_nm(queries: &[Track], train: &[Track]) -> Option<f64> {
    let (sum, n) = nearest_sum_nm(queries, train, true)?;
    (n > 0).then(|| sum / n as f64)
}

/// Sum over `queries` of the distance to the nearest window of `train` at least as long (of
/// another vessel with `other_vessel`), and how many queries had one.
fn nearest_sum_nm(queries: &[Track], train: &[Track], other_vessel: bool) -> Option<(f64, usize)> {
    use rayon::prelude::*;
    if queries.is_empty() || train.is_empty() {
        return None;
    }
    let d: Vec<f64> = queries
        .par_iter()
        .map(|t| {
            train
                .iter()
                .filter(|r| r.points.len() >= t.points.len() && !(other_vessel && r.mmsi == t.mmsi))
                .map(|r| track_dist(&t.points, &r.points[..t.points.len()]))
                .fold(f64::INFINITY, f64::min)
        })
        .filter(|d| d.is_finite())
        .collect();
    Some((d.iter().sum(), d.len()))
}

/// The measures of `candidate` against `reference`; `train` windows for the nearest-neighbour
/// distance; `land` for the land fraction.
pub fn assess(
    reference: &[Track],
    candidate: &[Track],
    train_windows: &[Track],
    land: Option<&LandMask>,
) -> Quality {
    let (r, c) = (samples(reference), samples(candidate));
    let sog_hi = r.sog.iter().cloned().fold(1.0, f64::max) * 1.2;
    let step_hi = r.step_nm.iter().cloned().fold(0.1, f64::max) * 1.5;
    let jsd_sog = jsd(
        &histogram(&r.sog, 0.0, sog_hi, 40),
        &histogram(&c.sog, 0.0, sog_hi, 40),
    );
    let jsd_step = jsd(
        &histogram(&r.step_nm, 0.0, step_hi, 40),
        &histogram(&c.step_nm, 0.0, step_hi, 40),
    );
    let jsd_turn = jsd(
        &histogram(&r.turn_deg, -180.0, 180.0, 72),
        &histogram(&c.turn_deg, -180.0, 180.0, 72),
    );
    // Spatial density on a 20 × 20 grid over the reference's box (points outside fall in the
    // edge cells, so a source that strays is penalised there).
    let b = bbox_of(&r.points);
    let cell = |p: &LatLon| {
        let i = (((p.lat_deg - b.lat_min_deg) / (b.lat_max_deg - b.lat_min_deg).max(1e-9)) * 20.0)
            .floor()
            .clamp(0.0, 19.0) as usize;
        let j = (((p.lon_deg - b.lon_min_deg) / (b.lon_max_deg - b.lon_min_deg).max(1e-9)) * 20.0)
            .floor()
            .clamp(0.0, 19.0) as usize;
        i * 20 + j
    };
    let mut hr = vec![0.0; 400];
    let mut hc = vec![0.0; 400];
    for p in &r.points {
        hr[cell(p)] += 1.0;
    }
    for p in &c.points {
        hc[cell(p)] += 1.0;
    }
    let land_fraction = land.and_then(|m| {
        let inside: Vec<&LatLon> = c.points.iter().filter(|p| m.bbox().contains(**p)).collect();
        (!inside.is_empty())
            .then(|| inside.iter().filter(|p| m.is_land(***p)).count() as f64 / inside.len() as f64)
    });
    Quality {
        tracks: candidate.len(),
        jsd_sog,
        jsd_step,
        jsd_turn,
        jsd_density: jsd(&hr, &hc),
        land_fraction,
        nn_dist_nm: nn_distance_nm(candidate, train_windows),
    }
}

/// A Gaussian random walk fitted to `train`: start points drawn from training points, and
/// per-step increments of latitude, longitude and SOG drawn from normals with the training
/// increments' means and standard deviations. `n` tracks of `len` points at `interval_ms`.
pub fn random_walk(
    train: &[Track],
    n: usize,
    len: usize,
    interval_ms: i64,
    seed: u64,
) -> Vec<Track> {
    let mut inc: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    let mut starts = Vec::new();
    for t in train {
        for w in t.points.windows(2) {
            inc[0].push(w[1].lat_deg - w[0].lat_deg);
            inc[1].push(w[1].lon_deg - w[0].lon_deg);
            inc[2].push(w[1].sog_kn - w[0].sog_kn);
        }
        starts.extend(t.points.iter().cloned());
    }
    let fit = |v: &Vec<f64>| {
        let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
        let s = (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len().max(1) as f64).sqrt();
        Normal::new(m, s.max(1e-9)).expect("finite")
    };
    let dists = [fit(&inc[0]), fit(&inc[1]), fit(&inc[2])];
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let s = if starts.is_empty() {
                TrackPoint {
                    time_ms: 0,
                    lat_deg: 0.0,
                    lon_deg: 0.0,
                    sog_kn: 0.0,
                    cog_deg: 0.0,
                    heading_deg: None,
                }
            } else {
                starts[rng.random_range(0..starts.len())]
            };
            let (mut lat, mut lon, mut sog) = (s.lat_deg, s.lon_deg, s.sog_kn);
            let mut pts = Vec::with_capacity(len);
            for k in 0..len {
                if k > 0 {
                    lat += dists[0].sample(&mut rng);
                    lon += dists[1].sample(&mut rng);
                    sog = (sog + dists[2].sample(&mut rng)).max(0.0);
                }
                pts.push(TrackPoint {
                    time_ms: s.time_ms + k as i64 * interval_ms,
                    lat_deg: lat,
                    lon_deg: lon,
                    sog_kn: sog,
                    cog_deg: 0.0,
                    heading_deg: None,
                });
            }
            Track {
                track_id: i as u64,
                mmsi: 980_000_000 + i as u32,
                vessel: Default::default(),
                points: pts,
            }
        })
        .collect()
}

/// `n` training windows of `len` points drawn at random: what a model that only memorised would
/// produce.
pub fn replay(train_windows: &[Track], n: usize, seed: u64) -> Vec<Track> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    if train_windows.is_empty() {
        return Vec::new();
    }
    (0..n)
        .map(|_| train_windows[rng.random_range(0..train_windows.len())].clone())
        .collect()
}

/// The training tracks cut into windows of `len` points at an eighth of `len` apart: what
/// generated tracks' nearest-neighbour distances are measured against.
pub fn training_windows(train: &[Track], len: usize) -> Vec<Track> {
    cut_windows(train, len, (len / 8).max(1))
}

/// One table from several: each source's measures as the mean over the tables, with their
/// standard deviations under `sd` (only when there are several) and `samples`, the count.
pub fn mean_table(
    tables: &[serde_json::Map<String, serde_json::Value>],
) -> serde_json::Map<String, serde_json::Value> {
    use serde_json::Value;
    let mut out = tables[0].clone();
    if tables.len() < 2 {
        return out;
    }
    for src in ["generated", "random_walk", "replay"] {
        let Some(Value::Object(first)) = tables[0].get(src) else {
            continue;
        };
        let mut mean = first.clone();
        let mut sd = serde_json::Map::new();
        for key in first.keys() {
            if key == "tracks" {
                continue;
            }
            let v: Vec<f64> = tables
                .iter()
                .filter_map(|t| t.get(src)?.get(key)?.as_f64())
                .collect();
            if v.len() == tables.len() {
                let (m, s) = mean_std(&v);
                mean.insert(key.clone(), m.into());
                sd.insert(key.clone(), s.into());
            }
        }
        mean.insert("sd".into(), Value::Object(sd));
        mean.insert("samples".into(), tables.len().into());
        out.insert(src.into(), Value::Object(mean));
    }
    out.insert("samples".into(), tables.len().into());
    out
}

/// The quality measures of each generated set (tracks, interval) against `real` (in windows of
/// the generated length), and with training tracks the random-walk and replay baselines (seeds
/// `seed`, `seed + 1`, … one per set) and the held-out and leave-one-vessel-out NN distances,
/// which depend on the window length only and are measured once per length: the objects
/// `seaway traffic eval --json` prints (one per set, before [`mean_table`]).
pub fn quality_tables(
    real: &[Track],
    gens: &[(&[Track], i64)],
    train: Option<&[Track]>,
    land: Option<&LandMask>,
    seed: u64,
) -> Result<Vec<serde_json::Map<String, serde_json::Value>>, serde_json::Error> {
    use serde_json::Value;
    // Per window length: the real windows, the training windows, and the two NN references.
    let mut refs: std::collections::BTreeMap<usize, (Vec<Track>, Vec<Track>, Value, Value)> =
        Default::default();
    let mut tables = Vec::new();
    for (i, &(gen, interval_ms)) in gens.iter().enumerate() {
        let len = gen.iter().map(|t| t.points.len()).max().unwrap_or(2);
        let (real_ref, train_w, heldout_nn, lovo_nn) = refs.entry(len).or_insert_with(|| {
            // Judge real tracks in windows of the generated length, so step and turn
            // statistics compare like with like.
            let real_w = cut_windows(real, len, len);
            let real_ref = if real_w.is_empty() {
                real.to_vec()
            } else {
                real_w
            };
            let train_w = train.map(|t| training_windows(t, len)).unwrap_or_default();
            let heldout = nn_distance_nm(&real_ref, &train_w).into();
            // The same novelty measured inside the training set (each training vessel's
            // windows against the other vessels'): a reference that does not hang on one split.
            let lovo = train
                .and_then(|t| leave_one_vessel_out_nn_nm(&cut_windows(t, len, len), &train_w))
                .into();
            (real_ref, train_w, heldout, lovo)
        });
        let seed = seed + i as u64;
        let mut out = serde_json::Map::new();
        out.insert(
            "generated".into(),
            serde_json::to_value(assess(real_ref, gen, train_w, land))?,
        );
        if let Some(tr) = train {
            let rw = random_walk(tr, gen.len(), len, interval_ms, seed);
            out.insert(
                "random_walk".into(),
                serde_json::to_value(assess(real_ref, &rw, train_w, land))?,
            );
            let rp = replay(train_w, gen.len(), seed);
            out.insert(
                "replay".into(),
                serde_json::to_value(assess(real_ref, &rp, train_w, land))?,
            );
            out.insert("heldout_nn_dist_nm".into(), heldout_nn.clone());
            out.insert("train_lovo_nn_dist_nm".into(), lovo_nn.clone());
        }
        out.insert("len".into(), len.into());
        out.insert("real_windows".into(), real_ref.len().into());
        tables.push(out);
    }
    Ok(tables)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jsd_bounds_and_symmetry() {
        assert_eq!(jsd(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]), 0.0);
        assert!((jsd(&[1.0, 0.0], &[0.0, 1.0]) - 1.0).abs() < 1e-12);
        let (a, b) = (
            jsd(&[3.0, 1.0, 0.0], &[1.0, 1.0, 2.0]),
            jsd(&[1.0, 1.0, 2.0], &[3.0, 1.0, 0.0]),
        );
        assert!((a - b).abs() < 1e-12 && a > 0.0 && a < 1.0);
    }

    fn line(lat: f64, n: usize, sog: f64) -> Track {
        Track {
            track_id: 0,
            mmsi: 1,
            vessel: Default::default(),
            points: (0..n)
                .map(|k| TrackPoint {
                    time_ms: k as i64 * 60_000,
                    lat_deg: lat,
                    lon_deg: 3.0 + k as f64 * 0.005,
                    sog_kn: sog,
                    cog_deg: 90.0,
                    heading_deg: None,
                })
                .collect(),
        }
    }

    #[test]
    fn identical_sets_score_zero_and_copies_sit_at_zero_distance() {
        let real = vec![line(55.0, 20, 10.0), line(55.1, 20, 12.0)];
        let q = assess(&real, &real, &real, None);
        assert_eq!(
            (q.jsd_sog, q.jsd_step, q.jsd_turn, q.jsd_density),
            (0.0, 0.0, 0.0, 0.0)
        );
        assert_eq!(q.nn_dist_nm, Some(0.0));
        let other = vec![line(55.05, 20, 20.0)];
        let q = assess(&real, &other, &real, None);
        assert!(q.jsd_sog > 0.9, "{q:?}");
        assert!(
            (q.nn_dist_nm.unwrap() - 3.0).abs() < 0.01,
            "0.05° of latitude = 3 nm"
        );
        let rw = random_walk(&real, 5, 20, 60_000, 1);
        assert_eq!((rw.len(), rw[0].points.len()), (5, 20));
    }
}
