//! `seaway traffic …`: the trajectory diffusion model.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use seaway_ais::quality::{mean_table, quality_tables};
use seaway_ais::tracks::{read_tracks, write_tracks, TracksMeta};
use seaway_core::progress::ProgressLine;
use seaway_core::track::Track;
use seaway_traffic_model::diffusion::{BetaSchedule, DmConfig};
use seaway_traffic_model::sample::{generate, land_mask, Generated, Lanes, Sampling};
use std::path::{Path, PathBuf};

#[derive(Subcommand)]
pub enum TrafficCommand {
    /// Train the DDPM on tracks into a model folder (or resume one).
    Train(TrainArgs),
    /// Generate tracks from a trained model (Parquet, the tracks schema).
    Sample(SampleArgs),
    /// Quality measures of generated tracks against real ones, beside the baselines.
    Eval(EvalArgs),
}

fn parse_schedule(s: &str) -> std::result::Result<BetaSchedule, String> {
    match s {
        "linear" => Ok(BetaSchedule::Linear),
        "cosine" => Ok(BetaSchedule::Cosine),
        _ => Err(format!("`{s}`: linear or cosine")),
    }
}

#[derive(Args)]
pub struct TrainArgs {
    /// Resampled tracks (from `seaway ais import` or `seaway ais synth`).
    #[arg(long, required_unless_present = "resume")]
    pub tracks: Option<PathBuf>,
    #[arg(long, required_unless_present = "resume")]
    pub out: Option<PathBuf>,
    /// Continue the model folder's training from its latest checkpoint.
    #[arg(long, conflicts_with_all = ["tracks", "out"])]
    pub resume: Option<PathBuf>,
    /// Points per trajectory T.
    #[arg(long, default_value_t = 64)]
    pub len: usize,
    /// Gradient steps [default: 3000]. With --resume, a larger number extends the training.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Fraction of the vessels held out of training (written to heldout.parquet).
    #[arg(long, default_value_t = 0.2)]
    pub holdout: f64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Diffusion steps N.
    #[arg(long, default_value_t = 500)]
    pub diffusion_steps: usize,
    /// linear or cosine β schedule.
    #[arg(long, default_value = "linear", value_parser = parse_schedule)]
    pub schedule: BetaSchedule,
    #[arg(long, default_value_t = 128)]
    pub batch_size: usize,
    /// Adam's learning rate.
    #[arg(long, default_value_t = 2e-4)]
    pub learning_rate: f64,
    /// Channels of the denoiser's residual blocks.
    #[arg(long, default_value_t = 64)]
    pub channels: usize,
    /// Training windows start every this many points.
    #[arg(long)]
    pub stride: Option<usize>,
    /// velocity (displacements between consecutive points; positions their running sum,
    /// placed at a centroid drawn near the training windows'), local (positions relative to
    /// each trajectory's centroid, placed likewise) or region (the paper's normalisation over
    /// the region).
    #[arg(long, default_value = "velocity")]
    pub frame: String,
    /// Show the denoiser where each window lies (velocity and local frames), so generated
    /// motion can follow the place's lanes; sampling then draws the place first.
    #[arg(long)]
    pub place: bool,
    /// Keep an exponential moving average of the weights with this decay and sample with it
    /// (0: none).
    #[arg(long, default_value_t = 0.0)]
    pub ema_decay: f64,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct SampleArgs {
    #[arg(long)]
    pub model: PathBuf,
    #[arg(long, default_value_t = 300)]
    pub n: usize,
    /// ddpm (ancestral, every step) or ddim (deterministic, --steps steps).
    #[arg(long, default_value = "ddim")]
    pub sampler: String,
    /// Steps of the DDIM sampler.
    #[arg(long, default_value_t = 50)]
    pub steps: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// First time of the generated tracks (default: the training data's first time).
    #[arg(long)]
    pub start: Option<String>,
    /// Land polygons (GeoJSON, optionally gzipped): a track placed with a point on land is
    /// placed again elsewhere. Default: the embedded Natural Earth land of the default region.
    #[arg(long)]
    pub land: Option<PathBuf>,
    /// Sample with the last training weights, not their moving average (models trained with
    /// --ema-decay).
    #[arg(long)]
    pub raw_weights: bool,
    /// Keep generated tracks within this distance (nm) of the water the training tracks sail (a
    /// 1 nm raster of their points and legs, widened by it): a track that leaves it is sampled
    /// again, first at the same place, as one touching land is. `auto`: how far each training
    /// vessel's windows lie from the other vessels' (the leave-one-vessel-out nearest-neighbour
    /// distance, from the training set alone); `off`: no lanes.
    #[arg(long, default_value = "auto", value_parser = Lanes::parse)]
    pub lane_margin_nm: Lanes,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct EvalArgs {
    /// Real tracks to judge against (the held-out set).
    #[arg(long)]
    pub real: PathBuf,
    /// Generated tracks; several files (e.g. one per sampling seed) give each measure as the
    /// mean over them, with its standard deviation, and the baselines drawn as many times
    /// (seeds --seed, --seed + 1, …).
    #[arg(long, num_args = 1.., required = true)]
    pub generated: Vec<PathBuf>,
    /// Training tracks: adds the random-walk and replay baselines and nearest-neighbour
    /// distances.
    #[arg(long)]
    pub train: Option<PathBuf>,
    /// Land polygons (GeoJSON, optionally gzipped) for the land fraction; default the
    /// embedded Natural Earth clip of the default region.
    #[arg(long)]
    pub land: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long)]
    pub json: bool,
}

pub fn run(c: TrafficCommand) -> Result<()> {
    match c {
        TrafficCommand::Train(a) => train(a),
        TrafficCommand::Sample(a) => sample(a),
        TrafficCommand::Eval(a) => eval(a),
    }
}

fn median_interval_ms(tracks: &[Track]) -> Option<i64> {
    let mut d: Vec<i64> = tracks
        .iter()
        .flat_map(|t| t.points.windows(2).map(|w| w[1].time_ms - w[0].time_ms))
        .filter(|d| *d > 0)
        .collect();
    d.sort_unstable();
    d.get(d.len() / 2).copied()
}

/// A new model folder `d` from `--tracks` (split by vessel, untrained).
fn create_model(a: &TrainArgs, d: &Path) -> Result<()> {
    if d.join("config.json").exists() {
        bail!(
            "{} already holds a model (continue it with --resume {0})",
            d.display()
        );
    }
    let tp = a.tracks.as_ref().expect("required without --resume");
    let (tracks, meta) = read_tracks(tp)?;
    let interval_ms = meta
        .interval_s
        .map(|s| (s * 1000.0).round() as i64)
        .or_else(|| median_interval_ms(&tracks))
        .with_context(|| {
            format!(
                "{}: no resampling interval and too few points to infer one",
                tp.display()
            )
        })?;
    let model = dm_config(a)?;
    seaway_traffic_model::model::create(
        d,
        tracks,
        interval_ms,
        model,
        a.steps.unwrap_or(3000),
        a.holdout,
        a.seed,
        &tp.display().to_string(),
    )?;
    Ok(())
}

/// The diffusion model's settings from the flags, each checked.
fn dm_config(a: &TrainArgs) -> Result<DmConfig> {
    if a.batch_size == 0 || a.diffusion_steps == 0 || a.channels == 0 {
        bail!("--batch-size, --diffusion-steps and --channels must be at least 1");
    }
    if a.stride == Some(0) {
        bail!("--stride must be at least 1 (points between window starts)");
    }
    if !(a.learning_rate > 0.0 && a.learning_rate < 1.0) {
        bail!("--learning-rate {}: above 0 and below 1", a.learning_rate);
    }
    if !(0.0..1.0).contains(&a.ema_decay) {
        bail!("--ema-decay {}: from 0 (none) to below 1", a.ema_decay);
    }
    Ok(DmConfig {
        len: a.len,
        diffusion_steps: a.diffusion_steps,
        schedule: a.schedule,
        batch_size: a.batch_size,
        learning_rate: a.learning_rate,
        channels: a.channels,
        stride: a.stride.unwrap_or((a.len / 8).max(1)),
        frame: a.frame.clone(),
        condition_on_place: a.place,
        ema_decay: a.ema_decay,
        ..DmConfig::default()
    })
}

fn train(a: TrainArgs) -> Result<()> {
    if a.steps == Some(0) {
        bail!("--steps must be at least 1 (gradient steps)");
    }
    let dir = match (&a.resume, &a.out) {
        (Some(d), _) => {
            if let Some(n) = a.steps {
                seaway_traffic_model::model::extend(d, n)?;
            }
            d.clone()
        }
        (None, Some(d)) => {
            create_model(&a, d)?;
            d.clone()
        }
        _ => bail!("give --tracks and --out, or --resume DIR"),
    };
    let cfg = seaway_traffic_model::model::load_config(&dir)?;
    let mut line = if a.json {
        ProgressLine::quiet()
    } else {
        ProgressLine::new()
    };
    let total = cfg.train_steps;
    let st = seaway_traffic_model::model::train(&dir, &mut |s, loss, wall| {
        line.show(
            s as f64 / total.max(1) as f64,
            &format!(
                "step {s}/{total}  loss {loss:.4}  {:.1} steps/s",
                s as f64 / wall.max(1e-9)
            ),
        )
    })?;
    line.done(&format!("trained to step {}", st.steps));
    let r = serde_json::json!({
        "model": dir.display().to_string(),
        "steps": st.steps,
        "loss": st.last_loss,
        "wall_s": st.wall_s,
        "steps_per_s": st.steps as f64 / st.wall_s.max(1e-9),
        "train_tracks": cfg.train_tracks,
        "heldout_tracks": cfg.heldout_tracks,
        "train_windows": cfg.train_windows,
        "len": cfg.model.len,
        "interval_s": cfg.interval_ms as f64 / 1000.0,
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "trained {}: {} steps, loss {:.4}, {:.0} s; {} training tracks ({} windows of {} points at {} s), {} held out",
            dir.display(), st.steps, st.last_loss, st.wall_s, cfg.train_tracks, cfg.train_windows,
            cfg.model.len, cfg.interval_ms / 1000, cfg.heldout_tracks
        );
    }
    Ok(())
}

fn sample(a: SampleArgs) -> Result<()> {
    if a.n == 0 {
        bail!("--n must be at least 1 (tracks to generate)");
    }
    let ddim = match a.sampler.as_str() {
        "ddpm" => None,
        "ddim" if a.steps == 0 => bail!("--steps must be at least 1 for the ddim sampler"),
        "ddim" => Some(a.steps),
        s => bail!("--sampler {s}: ddpm or ddim"),
    };
    let start = match &a.start {
        Some(s) => Some(
            seaway_core::time::parse_utc_ms(s)
                .with_context(|| format!("--start: `{s}` is not an ISO 8601 UTC time"))?,
        ),
        None => None,
    };
    let Generated {
        tracks,
        cfg,
        start_ms: t0,
        sample_s: secs,
        lane_margin_nm,
    } = generate(
        &a.model,
        &Sampling {
            n: a.n,
            ddim,
            seed: a.seed,
            start,
            land: a.land.as_deref(),
            raw_weights: a.raw_weights,
            lanes: a.lane_margin_nm,
        },
    )?;
    let mut extra = std::collections::BTreeMap::new();
    extra.insert(
        "seaway.config".into(),
        serde_json::json!({"model": a.model.display().to_string(), "n": a.n, "sampler": a.sampler, "steps": a.steps, "seed": a.seed, "start_ms": t0, "lane_margin_nm": lane_margin_nm}).to_string(),
    );
    write_tracks(
        &a.out,
        &tracks,
        &TracksMeta {
            interval_s: Some(cfg.interval_ms as f64 / 1000.0),
            source: Some(format!("seaway traffic sample ({})", a.model.display())),
            extra,
        },
    )?;
    let r = serde_json::json!({"out": a.out.display().to_string(), "tracks": tracks.len(), "len": cfg.model.len, "sampler": a.sampler, "steps": if ddim.is_some() { a.steps } else { cfg.model.diffusion_steps }, "seconds": secs, "lane_margin_nm": lane_margin_nm});
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        let lanes = match lane_margin_nm {
            Some(m) => format!(", kept within {m:.2} nm of the training lanes"),
            None => String::new(),
        };
        println!(
            "wrote {}: {} tracks of {} points ({} sampler{lanes}) in {secs:.2} s",
            a.out.display(),
            tracks.len(),
            cfg.model.len,
            a.sampler
        );
    }
    Ok(())
}

fn eval(a: EvalArgs) -> Result<()> {
    let (real, _) = read_tracks(&a.real)?;
    let gens = a
        .generated
        .iter()
        .map(|p| Ok(read_tracks(p)?))
        .collect::<Result<Vec<_>>>()?;
    if real.is_empty() || gens.iter().any(|(g, _)| g.is_empty()) {
        bail!("--real and every --generated file need tracks");
    }
    let mut bbox = seaway_core::geo::BBox::empty();
    for p in real
        .iter()
        .chain(gens.iter().flat_map(|(g, _)| g))
        .flat_map(|t| &t.points)
    {
        bbox.extend(seaway_core::geo::LatLon::new(p.lat_deg, p.lon_deg));
    }
    let land = land_mask(a.land.as_deref(), bbox)?;
    let train = match &a.train {
        Some(p) => Some(read_tracks(p)?.0),
        None => None,
    };
    let sets: Vec<(&[Track], i64)> = gens
        .iter()
        .map(|(gen, gmeta)| {
            let interval_ms = gmeta.interval_s.map(|s| (s * 1000.0) as i64);
            (gen.as_slice(), interval_ms.unwrap_or(60_000))
        })
        .collect();
    let tables = quality_tables(&real, &sets, train.as_deref(), land.as_ref(), a.seed)?;
    let out = mean_table(&tables);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        let k = tables.len();
        if k > 1 {
            println!("mean ± sd over {k} generated files (and {k} draws of each baseline)");
        }
        println!("| source | tracks | JSD SOG | JSD step | JSD turn | JSD density | on land | NN dist to train (nm) |");
        println!("|---|---|---|---|---|---|---|---|");
        for src in ["generated", "random_walk", "replay"] {
            if let Some(q) = out.get(src) {
                let f = |n: &str| match (q[n].as_f64(), q["sd"][n].as_f64()) {
                    (Some(v), Some(sd)) => format!("{v:.3} ± {sd:.3}"),
                    (Some(v), None) => format!("{v:.3}"),
                    _ => "–".into(),
                };
                println!(
                    "| {src} | {} | {} | {} | {} | {} | {} | {} |",
                    q["tracks"],
                    f("jsd_sog"),
                    f("jsd_step"),
                    f("jsd_turn"),
                    f("jsd_density"),
                    f("land_fraction"),
                    f("nn_dist_nm")
                );
            }
        }
        if let Some(h) = out.get("heldout_nn_dist_nm").and_then(|v| v.as_f64()) {
            println!("held-out real tracks: NN distance to train {h:.3} nm");
        }
        if let Some(h) = out.get("train_lovo_nn_dist_nm").and_then(|v| v.as_f64()) {
            println!("training tracks, each vessel against the others: NN distance {h:.3} nm");
        }
    }
    Ok(())
}
