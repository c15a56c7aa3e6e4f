//! The plan's first two stages: Table 1 and the environment's fuel model, and the traffic
//! diffusion model with its samples and quality table; and the fuel rate the environment
//! charges at each speed.

use crate::cache::read_keyed;
use crate::cache::read_result;
use crate::cache::stage_finish;
use crate::cache::stage_ready;
use crate::plan::ExperimentConfig;
use anyhow::Context;
use anyhow::Result;
use seaway_ais::quality::quality_tables;
use seaway_ais::synth::SynthConfig;
use seaway_ais::tracks::read_tracks;
use seaway_ais::tracks::write_tracks;
use seaway_ais::tracks::TracksMeta;
use seaway_core::io::write_atomic;
use seaway_core::land::Land;
use seaway_core::progress::ProgressLine;
use seaway_fuel::compare::{compare, matrix, targets, CompareSettings};
use seaway_fuel::eval::metrics;
use seaway_fuel::eval::split;
use seaway_fuel::models::ModelKind;
use seaway_fuel::models::ModelParams;
use seaway_fuel::models::TrainedModel;
use seaway_fuel::records::record_interval_h;
use seaway_fuel::records::write_records;
use seaway_fuel::records::{read_records, Record};
use seaway_fuel::synth::generate_fleet;
use seaway_fuel::synth::FleetConfig;
use seaway_fuel::FeatureEncoder;
use seaway_fuel::FeatureMode;
use seaway_sim::env::NavEnv;
use seaway_sim::env::World;
use seaway_sim::policy::sail_steady;
use seaway_sim::scenario::Scenario;
use seaway_traffic_model::sample::{generate, Generated, Sampling};
use serde_json::json;
use serde_json::Value;
use std::path::Path;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// Table 1 and the environment's fuel model: generated noon reports, every model compared on
/// the plan's split (every vessel-day on one side), and a GBDT trained on the training split for the environment.
pub(crate) fn fuel_stage(
    cfg: &ExperimentConfig,
    dir: &Path,
    bar: &mut ProgressLine,
) -> Result<Value> {
    // Version 2: the generator's loading condition (laden and ballast legs).
    let settings = json!({"fuel": cfg.fuel, "seed": cfg.seed, "version": 2});
    if stage_ready(dir, &settings)? && dir.join("gbdt.json").exists() {
        return read_result(dir);
    }
    std::fs::create_dir_all(dir)?;
    let f = &cfg.fuel;
    let recs = generate_fleet(&FleetConfig {
        vessels: f.vessels,
        days: f.days,
        seed: cfg.seed,
        ..Default::default()
    });
    let data = dir.join("records.csv");
    write_records(&data, &recs)?;
    bar.show(
        0.02,
        &format!(
            "fuel models: comparing {} on {} records",
            f.models.join(", "),
            recs.len()
        ),
    );
    let params = ModelParams {
        trees: f.trees,
        early_stopping_rounds: f.early_stopping,
        seed: cfg.seed,
        ..ModelParams::default()
    };
    // One model at a time, each kept in `model-NAME.json`: an interrupted stage resumes at the
    // model it was fitting (on the full plan one model takes the better part of an hour). Each
    // model's result depends only on the records, the split and its own seed, so this gives
    // what one comparison of all of them gives.
    let mut rows: Vec<Value> = Vec::new();
    let mut split_info = Value::Null;
    // Seconds each model's comparison took when it ran (caches from before they were timed
    // count 0), then the environment's GBDT: the stage's own time, whatever the interruptions.
    let mut compare_s = 0.0;
    // The records as written and read back, read once, when a model is to be compared.
    let mut written = None;
    for (i, name) in f.models.iter().enumerate() {
        let v = compared_model(cfg, dir, &settings, name, &params, &mut written, || {
            bar.show(
                0.02 + 0.06 * i as f64 / f.models.len() as f64,
                &format!("fuel models: {name} on {} records", recs.len()),
            )
        })?;
        rows.extend(v["rows"].as_array().cloned().unwrap_or_default());
        split_info = v["split"].clone();
        compare_s += v["wall_s"].as_f64().unwrap_or(0.0);
    }
    let env_started = Instant::now();
    let table = json!({"models": rows, "split": split_info});
    bar.show(0.08, "fuel models: the environment's GBDT");
    let (env_model, scatter) = env_gbdt(cfg, &recs, &params, &dir.join("gbdt.json"))?;
    let result = json!({
        "models": table["models"],
        "split": table["split"],
        "env_model": env_model,
        "scatter": scatter,
        "wall_s": compare_s + env_started.elapsed().as_secs_f64(),
    });
    stage_finish(dir, &settings, &result)?;
    Ok(result)
}

/// One model's Table 1 rows on the stage's records (`records.csv` in `dir`), kept in
/// `model-NAME.json` under the stage's settings: read back when it is there, else compared
/// (after `starting`) on `written` (the records as read back, read here the first time) and
/// written.
fn compared_model(
    cfg: &ExperimentConfig,
    dir: &Path,
    settings: &Value,
    name: &str,
    params: &ModelParams,
    written: &mut Option<Vec<Record>>,
    starting: impl FnOnce(),
) -> Result<Value> {
    let cache = dir.join(format!("model-{name}.json"));
    let key = json!({"settings": settings, "model": name});
    if let Some(v) = read_keyed(&cache, &key) {
        return Ok(v);
    }
    starting();
    let f = &cfg.fuel;
    let started = Instant::now();
    let kind =
        ModelKind::parse(name).with_context(|| format!("fuel.models: `{name}` is not a model"))?;
    let compare_settings = CompareSettings {
        models: vec![kind],
        params: params.clone(),
        modes: vec![FeatureMode::Paper],
        tune: f.tune,
        repeats: f.repeats,
        split: f.split,
        export_split: None,
    };
    // Compared on the records as written (and read back), like `seaway fuel compare`.
    let data = dir.join("records.csv");
    if written.is_none() {
        *written = Some(read_records(&data)?);
    }
    let recs = written.as_deref().expect("read above");
    let table = compare(recs, &data, &compare_settings, &mut |_| {})?.to_json();
    let v = json!({"key": key, "rows": table["models"], "split": table["split"],
                   "wall_s": started.elapsed().as_secs_f64()});
    write_atomic(&cache, &serde_json::to_vec_pretty(&v)?)?;
    Ok(v)
}

/// The GBDT the environment calls, trained on the plan's training split of `recs` and saved to
/// `path`: its test metrics and rounds, and `fuel.scatter_points` (actual, predicted) test rows.
fn env_gbdt(
    cfg: &ExperimentConfig,
    recs: &[Record],
    params: &ModelParams,
    path: &Path,
) -> Result<(Value, Vec<[f64; 2]>)> {
    let f = &cfg.fuel;
    let split = split(recs, f.split, cfg.seed);
    let enc = FeatureEncoder::new(FeatureMode::Paper);
    let rows = |idx: &[usize]| (matrix(&enc, recs, idx), targets(recs, idx));
    let ((x, y), (vx, vy), (tx, ty)) = (rows(&split.train), rows(&split.valid), rows(&split.test));
    let kind = ModelKind::parse("gbdt").expect("gbdt is a model");
    let m = TrainedModel::fit(kind, enc, params, &x, &y, Some((&vx, &vy)))?
        .with_record_interval_h(record_interval_h(recs).unwrap_or(1.0));
    m.save(path)?;
    let pred = m.predict_matrix(&tx);
    let every = (ty.len() / f.scatter_points.max(1)).max(1);
    let scatter: Vec<[f64; 2]> = ty
        .iter()
        .zip(&pred)
        .step_by(every)
        .map(|(&a, &b)| [a, b])
        .collect();
    Ok((
        json!({"test": metrics(&pred, &ty), "rounds": m.rounds}),
        scatter,
    ))
}

/// The traffic stage's model folder `dm_dir`: the embedded synthetic traffic of the default
/// region (kept in `dir/tracks.parquet`), split by vessel, untrained.
fn create_model(cfg: &ExperimentConfig, dir: &Path, dm_dir: &Path, interval_ms: i64) -> Result<()> {
    let t = &cfg.traffic;
    let (tracks, meta) = seaway_ais::synth::generate(&SynthConfig {
        region: "default".into(),
        start_ms: seaway_core::time::parse_utc_ms("2024-02-08T00:00:00Z").expect("a fixed time"),
        hours: t.hours,
        vessels: t.vessels,
        seed: cfg.seed,
        interval_ms,
    })?;
    write_tracks(&dir.join("tracks.parquet"), &tracks, &meta)?;
    let model = seaway_traffic_model::diffusion::DmConfig {
        len: t.len,
        stride: (t.len / 8).max(1),
        condition_on_place: t.place,
        ..Default::default()
    };
    seaway_traffic_model::model::create(
        dm_dir,
        tracks,
        interval_ms,
        model,
        t.steps,
        t.holdout,
        cfg.seed,
        "seaway ais synth (embedded default region)",
    )?;
    Ok(())
}

/// The trained model's samples (written to `dir/generated.parquet`) and their quality table
/// against the held-out vessels, with the baselines.
fn sample_and_judge(
    cfg: &ExperimentConfig,
    dir: &Path,
    dm_dir: &Path,
) -> Result<(Generated, Value)> {
    let t = &cfg.traffic;
    let g = generate(
        dm_dir,
        &Sampling {
            n: t.samples,
            ddim: Some(t.sampler_steps.max(1)),
            seed: cfg.seed,
            start: None,
            land: None,
            raw_weights: false,
            lanes: t.lanes()?,
        },
    )?;
    let (gen, dcfg) = (&g.tracks, &g.cfg);
    write_tracks(
        &dir.join("generated.parquet"),
        gen,
        &TracksMeta {
            interval_s: Some(dcfg.interval_ms as f64 / 1000.0),
            source: Some("seaway experiment (diffusion model, DDIM)".into()),
            extra: Default::default(),
        },
    )?;
    let (train_t, _) = read_tracks(&dm_dir.join("train.parquet"))?;
    let (held, _) = read_tracks(&dm_dir.join("heldout.parquet"))?;
    let land = Land::embedded().mask(seaway_core::land::DEFAULT_REGION, 0.01);
    let q = quality_tables(
        &held,
        &[(gen, dcfg.interval_ms)],
        Some(&train_t),
        Some(&land),
        cfg.seed,
    )?
    .remove(0);
    Ok((g, Value::Object(q)))
}

/// The traffic diffusion model on the embedded synthetic traffic of the default region, its
/// samples, and the quality table against held-out vessels with the baselines.
pub(crate) fn traffic_stage(
    cfg: &ExperimentConfig,
    dir: &Path,
    bar: &mut ProgressLine,
) -> Result<Value> {
    let t = &cfg.traffic;
    // Version 2: dilated denoiser blocks and place conditioning.
    let settings = json!({"traffic": t, "seed": cfg.seed, "version": 2});
    if stage_ready(dir, &settings)? {
        return read_result(dir);
    }
    // Only the model folder resumes (its checkpoints); the rest is quick to redo. The model
    // stays when only the sampling settings changed.
    let dm_dir = dir.join("dm");
    let training = |v: &Value| {
        let mut v = v.clone();
        if let Some(t) = v.get_mut("traffic").and_then(|t| t.as_object_mut()) {
            for k in ["samples", "sampler_steps", "lanes"] {
                t.remove(k);
            }
        }
        v
    };
    let stale = std::fs::read_to_string(dir.join("plan.json"))
        .ok()
        .and_then(|s| serde_json::from_str::<Value>(&s).ok())
        .map(|v| training(&v))
        != Some(training(&settings));
    if stale && dir.exists() {
        std::fs::remove_dir_all(dir).with_context(|| format!("clearing {}", dir.display()))?;
    }
    std::fs::create_dir_all(dir)?;
    write_atomic(
        dir.join("plan.json"),
        &serde_json::to_vec_pretty(&settings)?,
    )?;
    let interval_ms = (t.interval_min * 60_000.0).round() as i64;
    if !dm_dir.join("config.json").exists() {
        create_model(cfg, dir, &dm_dir, interval_ms)?;
    }
    let total = t.steps.max(1) as f64;
    let dm_state = seaway_traffic_model::model::train(&dm_dir, &mut |s, loss, _| {
        bar.show(
            0.10 + 0.09 * s as f64 / total,
            &format!(
                "traffic diffusion model: step {s}/{} loss {loss:.4}",
                t.steps
            ),
        )
    })?;
    bar.show(0.19, "traffic diffusion model: sampling and judging");
    let judged = Instant::now();
    let (g, q) = sample_and_judge(cfg, dir, &dm_dir)?;
    let dcfg = &g.cfg;
    let result = json!({
        "quality": q,
        "train_tracks": dcfg.train_tracks,
        "heldout_tracks": dcfg.heldout_tracks,
        "train_windows": dcfg.train_windows,
        "lane_margin_nm": g.lane_margin_nm,
        // Training (over every resume) plus sampling and judging.
        "wall_s": dm_state.wall_s + judged.elapsed().as_secs_f64(),
    });
    stage_finish(dir, &settings, &result)?;
    Ok(result)
}

pub(crate) fn env_fuel_model(cfg: &ExperimentConfig, out: &Path) -> Option<PathBuf> {
    cfg.agents
        .fuel_model
        .then(|| out.join("fuel").join("gbdt.json"))
}

/// The fuel rate the environment charges the own ship for sailing steadily at each speed through
/// water (5 h from the case's start, no turning; the mean over the steps sailed), with the
/// environment's fuel model and with the physics formula: the fuel signal the agents learn from,
/// shown so that a model that does not rise with speed is seen before its runs are read.
pub(crate) fn env_speed_curve(scenario: &Scenario, fuel_model: Option<&Path>) -> Result<Value> {
    let mut s = scenario.clone().held_out_traffic();
    // The rate does not depend on traffic: one vessel, one realisation, to keep this cheap.
    s.traffic.vessels = 1;
    s.traffic.seed_pool = 1;
    let model = match fuel_model {
        Some(p) => Some(World::with_fuel(
            s.clone(),
            Box::new(TrainedModel::load(p)?),
        )?),
        None => None,
    };
    let physics = World::new(s)?;
    let rate = |w: &Arc<World>, stw_kn: f64| -> Result<f64> {
        let mut env = NavEnv::new(w.clone())?;
        let m = sail_steady(
            &mut env,
            stw_kn,
            1_000_000,
            w.scenario.curriculum.episodes,
            30,
        )?;
        let hours = m.steps as f64 * w.scenario.time.step_min / 60.0;
        Ok(m.afc / hours.max(1e-9))
    };
    let o = &physics.scenario.own_ship;
    let mut rows = Vec::new();
    for k in 0..6 {
        let stw = o.stw_min_kn + (o.stw_max_kn - o.stw_min_kn) * k as f64 / 5.0;
        let model_rate = match &model {
            Some(w) => Some(rate(w, stw)?),
            None => None,
        };
        rows.push(json!({"stw_kn": stw, "model_mt_per_h": model_rate,
                         "physics_mt_per_h": rate(&physics, stw)?}));
    }
    Ok(json!({"scenario": scenario.name, "rows": rows}))
}
