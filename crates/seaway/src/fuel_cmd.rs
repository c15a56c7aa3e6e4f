//! `seaway fuel …`

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use seaway_core::time::parse_utc_ms;
use seaway_fuel::compare::{matrix, targets, CompareSettings, Comparison};
use seaway_fuel::eval::{metrics, Metrics, SplitKind};
use seaway_fuel::features::{FeatureEncoder, FeatureMode, FuelInput};
use seaway_fuel::models::{FuelModel, ModelKind, ModelParams, TrainedModel};
use seaway_fuel::records::{read_records, record_interval_h, write_records, Mode, Record};
use seaway_fuel::synth::{generate_fleet, FleetConfig};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Subcommand)]
pub enum FuelCommand {
    /// Generate realistic hourly operational records for a fleet (CSV).
    Synth(SynthArgs),
    /// Train one model on records and save it (JSON).
    Train(TrainArgs),
    /// Evaluate a saved model on records: MAE, RMSE, R².
    Eval(ModelDataArgs),
    /// Predict the fuel rate of every record (CSV on standard output or --out).
    Predict(PredictArgs),
    /// The paper's Table 1: every model on a split that keeps each vessel-day on one side (`--split`).
    Compare(CompareArgs),
    /// Benchmark: single-row and batch prediction speed of a saved model (--json keys:
    /// predict_one_us, predict_one_calls, row_layout, batch_rows, batch_rows_per_s, threads).
    Bench(ModelDataArgs),
}

#[derive(Args)]
pub struct SynthArgs {
    #[arg(long, default_value_t = 300)]
    pub vessels: usize,
    #[arg(long, default_value_t = 730.0)]
    pub days: f64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// First record (UTC).
    #[arg(long, default_value = "2023-01-01T00:00:00Z")]
    pub start: String,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long)]
    pub json: bool,
}

/// Model hyperparameters as flags (defaults: the paper's XGBoost set-up).
#[derive(Args, Clone)]
pub struct ParamArgs {
    /// Boosting rounds (gbdt, lgbm).
    #[arg(long, default_value_t = 300)]
    pub trees: usize,
    /// Trees of the forests (rf, et).
    #[arg(long, default_value_t = 100)]
    pub forest_trees: usize,
    /// Maximum tree depth (gbdt; XGBoost's default).
    #[arg(long, default_value_t = 6)]
    pub depth: usize,
    #[arg(long, default_value_t = 0.1)]
    pub learning_rate: f64,
    /// L2 regularisation of leaf weights.
    #[arg(long, default_value_t = 1.0)]
    pub lambda: f64,
    /// Histogram bins per feature.
    #[arg(long, default_value_t = 256)]
    pub bins: usize,
    /// Leaf budget of the leaf-wise GBDT (lgbm).
    #[arg(long, default_value_t = 255)]
    pub leaves: usize,
    /// Maximum depth of forest trees (rf, et).
    #[arg(long, default_value_t = 14)]
    pub forest_depth: usize,
    /// Row sampling per boosting round (gbdt, lgbm).
    #[arg(long, default_value_t = 1.0)]
    pub subsample: f64,
    /// Column sampling per tree (gbdt, lgbm).
    #[arg(long, default_value_t = 1.0)]
    pub colsample: f64,
    /// Minimum hessian sum (rows, for squared error) in a leaf (gbdt, lgbm).
    #[arg(long, default_value_t = 1.0)]
    pub min_child_weight: f64,
    /// Stop boosting after this many rounds without validation improvement (0: never).
    #[arg(long, default_value_t = 20)]
    pub early_stopping: usize,
    /// Epochs of SVR and MLP training.
    #[arg(long, default_value_t = 20)]
    pub epochs: usize,
    /// Training rows at most for SVR and MLP (a seeded sample).
    #[arg(long, default_value_t = 100_000)]
    pub max_rows_dense: usize,
    /// Features: `paper` (86, with SOG) or `physics` (87, STW and current along track).
    #[arg(long, default_value = "paper")]
    pub features: String,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (0: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

impl Default for ParamArgs {
    /// The flags' defaults, from the one place that states them.
    fn default() -> Self {
        #[derive(clap::Parser)]
        struct Wrap {
            #[command(flatten)]
            p: ParamArgs,
        }
        <Wrap as clap::Parser>::parse_from(["seaway"]).p
    }
}

impl ParamArgs {
    pub fn params(&self) -> ModelParams {
        ModelParams {
            trees: self.trees,
            forest_trees: self.forest_trees,
            depth: self.depth,
            learning_rate: self.learning_rate,
            lambda: self.lambda,
            bins: self.bins,
            leaves: self.leaves,
            forest_depth: self.forest_depth,
            subsample: self.subsample,
            colsample: self.colsample,
            min_child_weight: self.min_child_weight,
            early_stopping_rounds: self.early_stopping,
            epochs: self.epochs,
            max_rows_dense: self.max_rows_dense,
            seed: self.seed,
            threads: self.threads,
            ..ModelParams::default()
        }
    }
    fn modes(&self) -> Result<Vec<FeatureMode>> {
        match self.features.as_str() {
            "both" => Ok(vec![FeatureMode::Paper, FeatureMode::Physics]),
            s => Ok(vec![FeatureMode::parse(s).with_context(|| {
                format!("--features: `{s}` is not paper, physics or both")
            })?]),
        }
    }
}

#[derive(Args)]
pub struct TrainArgs {
    #[arg(long)]
    pub data: PathBuf,
    /// gbdt, lgbm, rf, et, svr or mlp.
    #[arg(long, default_value = "gbdt")]
    pub model: String,
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub p: ParamArgs,
    #[arg(long)]
    pub json: bool,
}

/// A model and records to run it on (`eval`, `bench`).
#[derive(Args)]
pub struct ModelDataArgs {
    /// A model saved by `fuel train`, or an XGBoost JSON model with --xgboost.
    #[arg(long)]
    pub model: PathBuf,
    #[arg(long)]
    pub data: PathBuf,
    /// The model file is XGBoost's JSON (`booster.save_model`), trained on the paper's 86 features.
    #[arg(long)]
    pub xgboost: bool,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct PredictArgs {
    #[arg(long)]
    pub model: PathBuf,
    #[arg(long)]
    pub data: PathBuf,
    #[arg(long)]
    pub xgboost: bool,
    /// Output CSV (written atomically); standard output when absent.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Args)]
pub struct CompareArgs {
    #[arg(long)]
    pub data: PathBuf,
    /// Models to compare, comma-separated.
    #[arg(long, default_value = "svr,mlp,et,lgbm,rf,gbdt")]
    pub models: String,
    #[command(flatten)]
    pub p: ParamArgs,
    /// Use the given hyperparameters as they are, instead of choosing each model's capacity
    /// (depth, leaves, hidden sizes or kernel width; four settings each) on the validation split.
    #[arg(long)]
    pub no_tune: bool,
    /// Repeat with this many different splits (seeds seed, seed+1, …) and report mean ± sd.
    #[arg(long, default_value_t = 1)]
    pub repeats: usize,
    /// What the test set holds out, each keeping every vessel-day on one side: `vessel-day`
    /// (random vessel-days, 70/10/20: a fleet predicting its own ships, as the paper's noon
    /// reports), `later` (every vessel, the last 30 % of the span), `unseen` (held-out vessels in
    /// the last 30 %: ships never seen).
    #[arg(long, default_value = "vessel-day", value_parser = parse_split)]
    pub split: SplitKind,
    /// Write the encoded train/valid/test matrices as CSV here (for side-by-side benchmarks).
    #[arg(long)]
    pub export_split: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

fn parse_split(s: &str) -> std::result::Result<SplitKind, String> {
    SplitKind::parse(s)
        .ok_or_else(|| format!("unknown split `{s}`; use one of {}", SplitKind::NAMES))
}

pub fn run(c: FuelCommand) -> Result<()> {
    match c {
        FuelCommand::Synth(a) => synth(a),
        FuelCommand::Train(a) => train(a),
        FuelCommand::Eval(a) => eval(a),
        FuelCommand::Predict(a) => predict(a),
        FuelCommand::Compare(a) => compare(a),
        FuelCommand::Bench(a) => bench(a),
    }
}

#[derive(Serialize)]
struct SynthSummary {
    rows: usize,
    vessels: usize,
    hours_at_sea: usize,
    hours_in_port: usize,
    hours_at_anchor: usize,
    /// Vessels by ship type.
    by_type: BTreeMap<String, usize>,
    fcr_mt_per_h_median_at_sea: f64,
    out: String,
}

fn synth(a: SynthArgs) -> Result<()> {
    let cfg = FleetConfig {
        vessels: a.vessels,
        days: a.days,
        seed: a.seed,
        start_ms: parse_utc_ms(&a.start)
            .with_context(|| format!("--start: `{}` is not a UTC time", a.start))?,
    };
    if cfg.vessels == 0 || !(cfg.days > 0.0) {
        bail!("--vessels and --days must be positive");
    }
    // Records are hourly: less than an hour would write a file of no rows.
    if cfg.days < seaway_fuel::synth::MIN_DAYS {
        bail!("--days {}: less than one hour of records", cfg.days);
    }
    let recs = generate_fleet(&cfg);
    write_records(&a.out, &recs)?;
    let config_path = sidecar(&a.out, "config.json");
    seaway_core::io::write_atomic(&config_path, serde_json::to_string_pretty(&cfg)?.as_bytes())?;
    let mut by_type = BTreeMap::new();
    let mut seen = std::collections::HashSet::new();
    for r in &recs {
        if seen.insert(r.vessel_id) {
            *by_type.entry(r.ship_type.name().to_string()).or_default() += 1;
        }
    }
    let mut sea: Vec<f64> = recs
        .iter()
        .filter(|r| r.mode == Some(Mode::Sea))
        .map(|r| r.fcr_mt_per_h)
        .collect();
    sea.sort_by(f64::total_cmp);
    let s = SynthSummary {
        rows: recs.len(),
        vessels: seen.len(),
        hours_at_sea: sea.len(),
        hours_in_port: recs.iter().filter(|r| r.mode == Some(Mode::Port)).count(),
        hours_at_anchor: recs.iter().filter(|r| r.mode == Some(Mode::Anchor)).count(),
        by_type,
        fcr_mt_per_h_median_at_sea: sea.get(sea.len() / 2).copied().unwrap_or(0.0),
        out: a.out.display().to_string(),
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        println!(
            "records           {} hourly rows, {} vessels",
            s.rows, s.vessels
        );
        println!(
            "hours             {} at sea, {} in port, {} at anchor",
            s.hours_at_sea, s.hours_in_port, s.hours_at_anchor
        );
        println!(
            "vessels by type   {}",
            s.by_type
                .iter()
                .map(|(k, v)| format!("{k}: {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!("median FCR at sea {:.3} t/h", s.fcr_mt_per_h_median_at_sea);
        println!(
            "wrote             {} (config: {})",
            s.out,
            config_path.display()
        );
    }
    Ok(())
}

/// `records.csv` → `records.config.json` beside it.
fn sidecar(p: &Path, suffix: &str) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    p.with_file_name(format!("{stem}.{suffix}"))
}

/// The model kind named `s`; `flag` names the option it came from in the error.
fn kind(flag: &str, s: &str) -> Result<ModelKind> {
    ModelKind::parse(s.trim())
        .with_context(|| format!("{flag}: `{s}` is not one of gbdt, lgbm, rf, et, svr, mlp"))
}

#[derive(Serialize)]
struct TrainReport {
    model: String,
    features: FeatureMode,
    rows_train: usize,
    rows_valid: usize,
    rounds: Option<usize>,
    /// The records' interval, hours: the environment scales its step's distance to it.
    record_interval_h: f64,
    fit_s: f64,
    valid: Option<Metrics>,
    out: String,
}

fn train(a: TrainArgs) -> Result<()> {
    let k = kind("--model", &a.model)?;
    let modes = a.p.modes()?;
    if modes.len() != 1 {
        bail!("--features: train takes paper or physics");
    }
    let enc = FeatureEncoder::new(modes[0]);
    let recs = read_records(&a.data)?;
    // Every tenth vessel validates (early stopping); no vessel is on both sides.
    let (tr, va): (Vec<usize>, Vec<usize>) =
        (0..recs.len()).partition(|&i| recs[i].vessel_id % 10 != 7);
    let (tr, va) = if va.is_empty() || tr.is_empty() {
        ((0..recs.len()).collect(), Vec::new())
    } else {
        (tr, va)
    };
    let (x, y) = (matrix(&enc, &recs, &tr), targets(&recs, &tr));
    let (vx, vy) = (matrix(&enc, &recs, &va), targets(&recs, &va));
    let interval_h = record_interval_h(&recs).unwrap_or(1.0);
    let t = Instant::now();
    let m = TrainedModel::fit(k, enc, &a.p.params(), &x, &y, Some((&vx, &vy)))?
        .with_record_interval_h(interval_h);
    let fit_s = t.elapsed().as_secs_f64();
    m.save(&a.out)?;
    let valid = (!vy.is_empty()).then(|| metrics(&m.predict_matrix(&vx), &vy));
    let r = TrainReport {
        model: k.name().into(),
        features: enc.mode,
        rows_train: y.len(),
        rows_valid: vy.len(),
        rounds: m.rounds,
        record_interval_h: interval_h,
        fit_s,
        valid,
        out: a.out.display().to_string(),
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "model             {} ({:?} features, {})",
            r.model,
            r.features,
            enc.dim()
        );
        println!(
            "rows              {} train, {} validation (every tenth vessel)",
            r.rows_train, r.rows_valid
        );
        if let Some(n) = r.rounds {
            println!("rounds            {n}");
        }
        println!("record interval   {} h", r.record_interval_h);
        println!("fit               {:.2} s", r.fit_s);
        if let Some(v) = r.valid {
            println!(
                "validation        MAE {:.4}  RMSE {:.4}  R² {:.4}",
                v.mae, v.rmse, v.r2
            );
        }
        println!("wrote             {}", r.out);
    }
    Ok(())
}

fn load_model(path: &Path, xgboost: bool) -> Result<TrainedModel> {
    Ok(if xgboost {
        TrainedModel::from_xgboost_json(path, FeatureEncoder::new(FeatureMode::Paper))?
    } else {
        TrainedModel::load(path)?
    })
}

/// Loads a model and predicts every record of a file.
fn predict_all(
    model: &Path,
    xgboost: bool,
    data: &Path,
) -> Result<(TrainedModel, Vec<Record>, Vec<f64>)> {
    let m = load_model(model, xgboost)?;
    let recs = read_records(data)?;
    let all: Vec<usize> = (0..recs.len()).collect();
    let pred = m.predict_matrix(&matrix(&m.encoder, &recs, &all));
    Ok((m, recs, pred))
}

fn eval(a: ModelDataArgs) -> Result<()> {
    let (m, recs, pred) = predict_all(&a.model, a.xgboost, &a.data)?;
    let truth: Vec<f64> = recs.iter().map(|r| r.fcr_mt_per_h).collect();
    let mt = metrics(&pred, &truth);
    if a.json {
        println!(
            "{}",
            serde_json::json!({"model": m.kind.name(), "rows": recs.len(), "mae": mt.mae, "rmse": mt.rmse, "r2": mt.r2})
        );
    } else {
        println!(
            "{} on {} rows: MAE {:.4}  RMSE {:.4}  R² {:.4}",
            m.kind.name(),
            recs.len(),
            mt.mae,
            mt.rmse,
            mt.r2
        );
    }
    Ok(())
}

fn predict(a: PredictArgs) -> Result<()> {
    let (_, recs, pred) = predict_all(&a.model, a.xgboost, &a.data)?;
    let mut text = String::from("vessel_id,timestamp,fcr_mt_per_h,fcr_pred_mt_per_h\n");
    for (r, p) in recs.iter().zip(&pred) {
        text.push_str(&format!(
            "{},{},{:.6},{:.6}\n",
            r.vessel_id,
            seaway_core::time::format_utc(r.time_ms),
            r.fcr_mt_per_h,
            p
        ));
    }
    match a.out {
        Some(p) => {
            seaway_core::io::write_atomic(&p, text.as_bytes())?;
            // Stderr, like a progress note: stdout stays the predictions' channel.
            eprintln!("wrote {} ({} predictions)", p.display(), pred.len());
        }
        None => std::io::stdout().lock().write_all(text.as_bytes())?,
    }
    Ok(())
}

fn compare(a: CompareArgs) -> Result<()> {
    if a.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    let kinds: Vec<ModelKind> = a
        .models
        .split(',')
        .map(|s| kind("--models", s))
        .collect::<Result<_>>()?;
    let settings = CompareSettings {
        models: kinds,
        params: a.p.params(),
        modes: a.p.modes()?,
        tune: !a.no_tune,
        repeats: a.repeats,
        split: a.split,
        export_split: a.export_split.clone(),
    };
    let recs = read_records(&a.data)?;
    let quiet = a.json;
    let table = seaway_fuel::compare::compare(&recs, &a.data, &settings, &mut |s| {
        if !quiet {
            eprintln!(
                "  repeat {} {:<5} {:?}: R² {:.4} with {} ({:.1} s)",
                s.repeat + 1,
                s.model.name(),
                s.mode,
                s.r2,
                s.setting,
                s.fit_s
            );
        }
    })?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&table.to_json())?);
    } else {
        print_comparison(&table, a.split);
    }
    Ok(())
}

/// The comparison as Markdown tables, one per feature set.
fn print_comparison(table: &Comparison, split: SplitKind) {
    let s0 = &table.split;
    for (mode, rows) in &table.tables {
        println!(
            "Fuel models, {:?} features ({}); test = {}: train {} rows, validation {}, test {}; {} repeat(s), mean ± sd",
            mode, FeatureEncoder::new(*mode).dim(), split.describe(), s0.train, s0.valid, s0.test, s0.repeats
        );
        println!("| model | MAE (t/h) | RMSE (t/h) | R² | fit (s) | predict (s) | setting |");
        println!("|---|---|---|---|---|---|---|");
        for r in rows {
            println!(
                "| {} | {:.4} ± {:.4} | {:.4} ± {:.4} | {:.4} ± {:.4} | {:.2} | {:.3} | {} |",
                r.name,
                r.mae,
                r.mae_std,
                r.rmse,
                r.rmse_std,
                r.r2,
                r.r2_std,
                r.fit_s,
                r.predict_s,
                r.setting
            );
        }
    }
}

fn bench(a: ModelDataArgs) -> Result<()> {
    let m = load_model(&a.model, a.xgboost)?;
    let recs = read_records(&a.data)?;
    let inputs: Vec<FuelInput> = recs.iter().take(10_000).map(FuelInput::from).collect();
    // Single rows, one after another on one thread: the environment's case.
    let mut sink = 0.0;
    let t = Instant::now();
    let mut n = 0usize;
    while t.elapsed().as_secs_f64() < 2.0 {
        for x in &inputs {
            sink += m.predict_one(x);
        }
        n += inputs.len();
    }
    let one_us = t.elapsed().as_secs_f64() * 1e6 / n as f64;
    std::hint::black_box(sink);
    let all: Vec<usize> = (0..recs.len()).collect();
    let x = matrix(&m.encoder, &recs, &all);
    let t = Instant::now();
    let pred = m.predict_matrix(&x);
    let batch_s = t.elapsed().as_secs_f64();
    std::hint::black_box(pred);
    let r = serde_json::json!({
        "model": m.kind.name(),
        "predict_one_us": one_us,
        "predict_one_calls": n,
        "row_layout": m.row_layout(),
        "batch_rows": recs.len(),
        "batch_rows_per_s": recs.len() as f64 / batch_s,
        "threads": rayon::current_num_threads(),
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!("{}: one row {:.2} µs (encode + predict, one thread, {} calls, {} layout); batch {:.0} rows/s on {} threads", m.kind.name(), one_us, n, m.row_layout(), r["batch_rows_per_s"].as_f64().unwrap_or(0.0), r["threads"]);
    }
    Ok(())
}
