//! Training the traffic diffusion model into a model folder, with atomic checkpoints and resume.
//!
//! ```text
//! dm/
//!   config.json      the resolved run: model settings, normalisation, interval, seed, split
//!   train.parquet    the training vessels' tracks (all of them when there is no hold-out)
//!   heldout.parquet  the held-out vessels' tracks (with --holdout F > 0)
//!   losses.csv       step, loss (mean since the last row), wall_s
//!   checkpoint       names the latest checkpoint folder
//!   ckpt-NNNNNNN/    model.bpk, optim.bpk, state.json
//! ```

use crate::diffusion::{centroids, windows, Centroids, Ddpm, DmConfig, Norm};
use burn::module::Module;
use rand::SeedableRng;
use seaway_core::io::write_atomic;
use seaway_core::track::Track;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum DmError {
    #[error("{path}: {msg}")]
    File { path: PathBuf, msg: String },
    #[error("{0}")]
    Data(String),
}

impl From<seaway_core::checkpoint::CheckpointError> for DmError {
    fn from(e: seaway_core::checkpoint::CheckpointError) -> Self {
        DmError::File {
            path: e.path,
            msg: e.msg,
        }
    }
}

fn ferr(path: &Path, e: impl std::fmt::Display) -> DmError {
    DmError::File {
        path: path.to_path_buf(),
        msg: e.to_string(),
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DmRunConfig {
    pub model: DmConfig,
    pub norm: Norm,
    /// Where generated windows are placed (local frame).
    pub centroids: Centroids,
    /// The tracks' resampling interval: the time between a trajectory's points.
    pub interval_ms: i64,
    /// Gradient steps to train for.
    pub train_steps: u64,
    pub checkpoint_every: u64,
    pub seed: u64,
    pub holdout: f64,
    pub tracks_source: String,
    pub train_tracks: usize,
    pub heldout_tracks: usize,
    pub train_windows: usize,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct DmState {
    pub steps: u64,
    pub wall_s: f64,
    pub last_loss: f64,
}

/// Splits by vessel (MMSI): a fraction `holdout` of the vessels, chosen by a seeded hash, is
/// held out.
pub fn split_by_vessel(tracks: Vec<Track>, holdout: f64, seed: u64) -> (Vec<Track>, Vec<Track>) {
    let held = |mmsi: u32| {
        let mut z = (mmsi as u64) ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 / (1u64 << 53) as f64) < holdout
    };
    tracks.into_iter().partition(|t| !held(t.mmsi))
}

/// Creates the model folder: the split, the config, an empty loss log.
#[allow(clippy::too_many_arguments)]
pub fn create(
    dir: &Path,
    tracks: Vec<Track>,
    interval_ms: i64,
    model: DmConfig,
    train_steps: u64,
    holdout: f64,
    seed: u64,
    source: &str,
) -> Result<DmRunConfig, DmError> {
    if !(0.0..1.0).contains(&holdout) {
        return Err(DmError::Data(format!(
            "--holdout {holdout}: must be in [0, 1)"
        )));
    }
    if model.len < 2 {
        return Err(DmError::Data("--len must be at least 2".into()));
    }
    std::fs::create_dir_all(dir).map_err(|e| ferr(dir, e))?;
    let (train, held) = split_by_vessel(tracks, holdout, seed);
    let mut norm = Norm::fit(&train);
    match model.frame.as_str() {
        "velocity" => norm.velocitise(&train, model.len, model.stride),
        "local" => norm.localise(&train, model.len, model.stride),
        "region" => {}
        f => {
            return Err(DmError::Data(format!(
                "frame `{f}`: velocity, local or region"
            )))
        }
    }
    let cents = centroids(&train, model.len, model.stride);
    let (win, _) = windows(&train, &norm, model.len, model.stride, false);
    let n_win = win.len() / (model.len * 3);
    if n_win == 0 {
        return Err(DmError::Data(format!(
            "no training track has {} points: lower --len or resample more finely",
            model.len
        )));
    }
    let meta = seaway_ais::tracks::TracksMeta {
        interval_s: Some(interval_ms as f64 / 1000.0),
        source: Some(source.into()),
        extra: Default::default(),
    };
    let w = |name: &str, t: &[Track]| {
        let p = dir.join(name);
        seaway_ais::tracks::write_tracks(&p, t, &meta).map_err(|e| ferr(&p, e))
    };
    w("train.parquet", &train)?;
    if holdout > 0.0 {
        w("heldout.parquet", &held)?;
    }
    let cfg = DmRunConfig {
        model,
        norm,
        centroids: cents,
        interval_ms,
        train_steps,
        checkpoint_every: 200,
        seed,
        holdout,
        tracks_source: source.into(),
        train_tracks: train.len(),
        heldout_tracks: held.len(),
        train_windows: n_win,
    };
    let p = dir.join("config.json");
    write_atomic(&p, &serde_json::to_vec_pretty(&cfg).expect("serialises"))
        .map_err(|e| ferr(&p, e))?;
    let l = dir.join("losses.csv");
    write_atomic(&l, b"step,loss,wall_s\n").map_err(|e| ferr(&l, e))?;
    Ok(cfg)
}

/// Raises (or lowers, not below what is done) a model folder's training budget to `steps`.
pub fn extend(dir: &Path, steps: u64) -> Result<DmRunConfig, DmError> {
    let mut cfg = load_config(dir)?;
    let done = match seaway_core::checkpoint::latest(dir)? {
        Some(ck) => read_state(&ck)?.steps,
        None => 0,
    };
    cfg.train_steps = steps.max(done);
    let p = dir.join("config.json");
    write_atomic(&p, &serde_json::to_vec_pretty(&cfg).expect("serialises"))
        .map_err(|e| ferr(&p, e))?;
    Ok(cfg)
}

pub fn load_config(dir: &Path) -> Result<DmRunConfig, DmError> {
    let p = dir.join("config.json");
    let t = std::fs::read_to_string(&p).map_err(|e| ferr(&p, e))?;
    serde_json::from_str(&t).map_err(|e| ferr(&p, e))
}

/// Writes `ckpt-NNNNNNN/` (model, optimiser, `state.json`) and makes it the latest.
pub fn save(dir: &Path, dm: &Ddpm, st: &DmState) -> Result<(), DmError> {
    let name = format!("ckpt-{:07}", st.steps);
    seaway_core::checkpoint::commit(dir, &name, |tmp| {
        dm.model
            .clone()
            .save_file(tmp.join("model.bpk"))
            .map_err(|e| ferr(tmp, format!("{e:?}")))?;
        dm.optim
            .save(tmp.join("optim.bpk"))
            .map_err(|e| ferr(tmp, format!("{e:?}")))?;
        if let Some(ema) = &dm.ema {
            ema.clone()
                .save_file(tmp.join("ema.bpk"))
                .map_err(|e| ferr(tmp, format!("{e:?}")))?;
        }
        write_atomic(
            tmp.join("state.json"),
            &serde_json::to_vec_pretty(st).expect("serialises"),
        )
        .map_err(|e| ferr(tmp, e))
    })
}

/// A checkpoint's `state.json`.
fn read_state(ck: &Path) -> Result<DmState, DmError> {
    let sp = ck.join("state.json");
    serde_json::from_str(&std::fs::read_to_string(&sp).map_err(|e| ferr(&sp, e))?)
        .map_err(|e| ferr(&sp, e))
}

/// The model of a folder at its latest checkpoint (fresh weights when there is none).
pub fn load(dir: &Path) -> Result<(DmRunConfig, Ddpm, DmState), DmError> {
    let cfg = load_config(dir)?;
    let mut dm = Ddpm::new(cfg.model.clone(), cfg.norm, cfg.seed);
    let mut st = DmState::default();
    if let Some(ck) = seaway_core::checkpoint::latest(dir)? {
        st = read_state(&ck)?;
        let mp = ck.join("model.bpk");
        dm.model = dm
            .model
            .clone()
            .try_load_file(&mp)
            .map_err(|e| ferr(&mp, format!("{e:?}")))?;
        // The moving average; a checkpoint from before it was kept starts it at the weights.
        let ep = ck.join("ema.bpk");
        if dm.ema.is_some() {
            dm.ema = Some(if ep.exists() {
                dm.model
                    .clone()
                    .try_load_file(&ep)
                    .map_err(|e| ferr(&ep, format!("{e:?}")))?
            } else {
                dm.model.clone()
            });
            dm.ema_updates = st.steps;
        }
        let op = ck.join("optim.bpk");
        dm.optim = burn::optim::AdamConfig::new()
            .init()
            .load(&op)
            .map_err(|e| ferr(&op, format!("{e:?}")))?;
    }
    Ok((cfg, dm, st))
}

/// Trains the folder's model up to its `train_steps`, from its latest checkpoint.
/// `progress(steps, loss, wall_s)` is called after each logged block.
pub fn train(dir: &Path, progress: &mut dyn FnMut(u64, f64, f64)) -> Result<DmState, DmError> {
    let (cfg, mut dm, mut st) = load(dir)?;
    let tp = dir.join("train.parquet");
    let (train, _) = seaway_ais::tracks::read_tracks(&tp).map_err(|e| ferr(&tp, e))?;
    let (data, _) = windows(
        &train,
        &cfg.norm,
        cfg.model.len,
        cfg.model.stride,
        cfg.model.conditioned(),
    );
    // Losses logged after the checkpoint a resume starts from are written again.
    let lp = dir.join("losses.csv");
    let text = std::fs::read_to_string(&lp).unwrap_or_else(|_| "step,loss,wall_s\n".into());
    let kept: String = text
        .split_inclusive('\n')
        .enumerate()
        .filter(|(i, l)| {
            *i == 0
                || (l.ends_with('\n')
                    && l.split(',')
                        .next()
                        .and_then(|s| s.parse::<u64>().ok())
                        .is_some_and(|s| s <= st.steps))
        })
        .map(|(_, l)| l)
        .collect();
    write_atomic(&lp, kept.as_bytes()).map_err(|e| ferr(&lp, e))?;
    let mut log = std::fs::OpenOptions::new()
        .append(true)
        .open(&lp)
        .map_err(|e| ferr(&lp, e))?;
    let t0 = std::time::Instant::now();
    let wall0 = st.wall_s;
    let (mut sum, mut k) = (0.0, 0u64);
    while st.steps < cfg.train_steps {
        // One RNG per step: a resumed run draws what an uninterrupted one would.
        let mut rng = rand::rngs::StdRng::seed_from_u64(
            cfg.seed ^ st.steps.wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        sum += dm.train_step(&data, &mut rng) as f64;
        k += 1;
        st.steps += 1;
        st.wall_s = wall0 + t0.elapsed().as_secs_f64();
        let every = cfg.checkpoint_every.max(1);
        if st.steps % every == 0 || st.steps == cfg.train_steps {
            st.last_loss = sum / k as f64;
            writeln!(log, "{},{:.6},{:.2}", st.steps, st.last_loss, st.wall_s)
                .map_err(|e| ferr(&lp, e))?;
            log.flush().map_err(|e| ferr(&lp, e))?;
            save(dir, &dm, &st)?;
            progress(st.steps, st.last_loss, st.wall_s);
            (sum, k) = (0.0, 0);
        }
    }
    Ok(st)
}
