//! Sampling tracks from a trained model folder: off the land, and (with lanes) kept near the
//! training traffic, with static data drawn from the training vessels; what `seaway traffic
//! sample` writes and the experiment's traffic stage plays to the agents.

use crate::model::{load, DmError, DmRunConfig};
use seaway_ais::quality::{cut_windows, leave_one_vessel_out_nn_nm, training_windows};
use seaway_ais::support::LaneSupport;
use seaway_ais::tracks::read_tracks;
use seaway_core::land::{Land, LandMask};
use seaway_core::track::Track;
use std::path::Path;

/// What [`generate`] made.
pub struct Generated {
    pub tracks: Vec<Track>,
    pub cfg: DmRunConfig,
    pub start_ms: i64,
    /// Time of the sampler alone, s.
    pub sample_s: f64,
    /// The lanes' margin the tracks were kept in (`None`: no lanes).
    pub lane_margin_nm: Option<f64>,
}

/// Cell size of the lanes raster generated trajectories are kept in.
const LANE_CELL_NM: f64 = 1.0;

/// Whether and how far from the training traffic generated tracks may run
/// (`traffic sample --lane-margin-nm`, the experiment's `traffic.lanes`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lanes {
    Off,
    /// The training set's leave-one-vessel-out nearest-neighbour distance.
    Auto,
    Nm(f64),
}

impl Lanes {
    pub fn parse(s: &str) -> Result<Lanes, String> {
        match s {
            "off" => Ok(Lanes::Off),
            "auto" => Ok(Lanes::Auto),
            _ => match s.parse::<f64>() {
                Ok(v) if v.is_finite() && v >= 0.0 => Ok(Lanes::Nm(v)),
                _ => Err(format!(
                    "`{s}`: a distance in nm (0 or more), `auto` or `off`"
                )),
            },
        }
    }
}

/// How `traffic sample` (and the experiment's traffic stage) draws tracks.
#[derive(Clone, Copy)]
pub struct Sampling<'a> {
    pub n: usize,
    /// DDIM steps, or `None` for the ancestral DDPM sampler.
    pub ddim: Option<usize>,
    pub seed: u64,
    /// First time (default: the training data's first time).
    pub start: Option<i64>,
    /// Land polygons (default: the embedded land).
    pub land: Option<&'a Path>,
    pub raw_weights: bool,
    pub lanes: Lanes,
}

/// Tracks from the model folder `model` as `how` says, with static data drawn from the
/// training tracks, off the land and (with lanes) near the training traffic.
pub fn generate(model: &Path, how: &Sampling) -> Result<Generated, DmError> {
    let Sampling {
        n,
        ddim,
        seed,
        start,
        land,
        raw_weights,
        lanes,
    } = *how;
    let (cfg, mut dm, st) = load(model)?;
    dm.sample_raw_weights = raw_weights;
    if st.steps == 0 {
        return Err(DmError::Data(format!(
            "{}: the model has no checkpoint yet (train it first)",
            model.display()
        )));
    }
    let train_file = model.join("train.parquet");
    let (train, _) = read_tracks(&train_file).map_err(|e| DmError::Data(e.to_string()))?;
    let t0 = start.unwrap_or_else(|| {
        train
            .iter()
            .filter_map(|t| t.points.first().map(|p| p.time_ms))
            .min()
            .unwrap_or(0)
    });
    let statics: Vec<_> = train.iter().map(|t| t.vessel.clone()).collect();
    // The mask covers the training tracks with a margin of two degrees for the placements.
    let mut bbox = seaway_core::geo::BBox::empty();
    for p in train.iter().flat_map(|t| &t.points) {
        bbox.extend(seaway_core::geo::LatLon::new(p.lat_deg, p.lon_deg));
    }
    let bbox = seaway_core::geo::BBox::new(
        bbox.lat_min_deg - 2.0,
        bbox.lat_max_deg + 2.0,
        bbox.lon_min_deg - 2.0,
        bbox.lon_max_deg + 2.0,
    );
    let mask = land_mask(land, bbox)?;
    let lane_margin_nm = match lanes {
        Lanes::Off => None,
        Lanes::Nm(m) => Some(m),
        Lanes::Auto => {
            let len = cfg.model.len;
            let train_w = training_windows(&train, len);
            // At most 1,000 query windows (evenly spread): the cost is queries × windows.
            let queries = cut_windows(&train, len, len);
            let every = queries.len().div_ceil(1000).max(1);
            let queries: Vec<Track> = queries.into_iter().step_by(every).collect();
            let lovo = leave_one_vessel_out_nn_nm(&queries, &train_w);
            Some(lovo.ok_or_else(|| {
                DmError::Data(format!(
                    "{}: --lane-margin-nm auto needs windows of {len} points from two vessels \
                     or more (give a distance, or off)",
                    model.display()
                ))
            })?)
        }
    };
    let lanes = match lane_margin_nm {
        Some(m) => Some(
            LaneSupport::from_tracks(&train, LANE_CELL_NM, m).ok_or_else(|| {
                DmError::Data(format!(
                    "{}: no training points for the lanes",
                    model.display()
                ))
            })?,
        ),
        None => None,
    };
    let off_limits = |lat: f64, lon: f64| {
        mask.as_ref()
            .is_some_and(|m| m.is_land(seaway_core::geo::LatLon::new(lat, lon)))
            || lanes.as_ref().is_some_and(|l| !l.contains(lat, lon))
    };
    let t = std::time::Instant::now();
    let (x, places) = dm.generate(
        n,
        &cfg.centroids,
        (mask.is_some() || lanes.is_some()).then_some(&off_limits as &dyn Fn(f64, f64) -> bool),
        ddim,
        seed,
    );
    let sample_s = t.elapsed().as_secs_f64();
    let tracks = dm.to_tracks(&x, &places, t0, cfg.interval_ms, &statics, seed);
    Ok(Generated {
        tracks,
        cfg,
        start_ms: t0,
        sample_s,
        lane_margin_nm,
    })
}

/// The land over `bbox` from a GeoJSON file, or else the embedded land of the default region
/// where `bbox` meets it (none elsewhere).
pub fn land_mask(
    file: Option<&Path>,
    bbox: seaway_core::geo::BBox,
) -> Result<Option<LandMask>, DmError> {
    Ok(match file {
        Some(p) => Some(
            Land::read_file(p)
                .map_err(|e| DmError::Data(e.to_string()))?
                .mask(bbox, 0.01),
        ),
        None => {
            let e = seaway_core::land::DEFAULT_REGION;
            bbox.intersects(&e).then(|| Land::embedded().mask(e, 0.01))
        }
    })
}
