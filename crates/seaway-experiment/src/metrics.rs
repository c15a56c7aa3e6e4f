//! `metrics.json`: every number of the report, from the stages' results and each case's
//! evaluation episodes.

use crate::methods::ABLATION;
use crate::plan::ExperimentConfig;
use crate::CaseResult;
use anyhow::Context;
use anyhow::Result;
use seaway_core::stats::mean_std;
use seaway_sim::env::EpisodeMetrics;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// `metrics.json`: every number of the report, one object per table. Its keys are a stable
/// interface; these doc comments are their documentation. Fields are kept in the order of their
/// names, which is the order they are written in.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Metrics {
    /// Table 5: per case, the rows of `crl`, `crl_wo_cl` and `crl_potential` that the plan has.
    pub ablation: BTreeMap<String, BTreeMap<String, MethodSummary>>,
    /// Tables 2–4: per case (the scenario's name, `case1`…), per method (each of the plan's
    /// methods, then the reference policies `straight`, `planner` and `optimal`), the summary over every
    /// evaluation episode of every training seed.
    #[serde(flatten)]
    pub cases: BTreeMap<String, BTreeMap<String, MethodSummary>>,
    /// Table 1: per fuel model (`svr`, `mlp`, `et`, `lgbm`, `rf`, `gbdt`), its scores on the
    /// test split.
    pub fuel: BTreeMap<String, FuelScores>,
    /// How, where and how long the plan ran.
    pub meta: Meta,
    /// seaway's claims for its navigator `pilot` against `planner` and `optimal` on each case
    /// ([`crate::navigator::claims`]): `claims`, each with `id` (`caseK.…`), `claim`, `here`,
    /// `holds` and `clear` (the decisive gap exceeds its standard error); `judged` and `hold`
    /// count them. Null in a plan without `pilot`.
    #[serde(default, skip_serializing_if = "Value::is_null")]
    pub navigator: Value,
    /// The paper's 23 findings from its Tables 1–5 and its training-reward figure checked
    /// against this run ([`crate::paper::findings`]): `findings`, each with `id`, `finding`,
    /// `paper` and `here` (the values that decide it), `agrees` (`null` where the run lacks a
    /// method or case it needs) and `clear` (the decisive gap exceeds its standard error over
    /// evaluation episodes); `judged` and `agree` count them.
    pub paper: Value,
    /// The traffic diffusion model's quality against held-out tracks.
    pub traffic: TrafficQuality,
}

/// A value over episodes or seeds: mean and sample standard deviation of `n` values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    pub mean: f64,
    pub n: usize,
    pub sd: f64,
}

/// One method (or reference policy) on one case: each measure over every evaluation episode of
/// every training seed (`null` where no episode measured it: no arrival, no vessel met).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodSummary {
    /// AFC: fuel burnt, t.
    pub afc: Option<Stat>,
    /// AFC over the episodes that arrived: the fuel of making the voyage, t.
    #[serde(default)]
    pub afc_arrived: Option<Stat>,
    /// AR: the paper's accumulated reward.
    pub ar: Option<Stat>,
    /// 1 for an episode that arrived, 0 otherwise.
    pub arrival_rate: Option<Stat>,
    /// Arrival time minus the deadline, min (negative: early), over the arrivals.
    pub arrival_vs_deadline_min: Option<Stat>,
    /// The earliest and the latest arrival against the deadline, min (`null` without
    /// arrivals).
    #[serde(default)]
    pub arrival_window_min: Option<[f64; 2]>,
    /// ASS: the paper's accumulated safety score (higher is riskier).
    pub ass: Option<Stat>,
    /// Close-quarters situations met (COLREGs encounters inside the safe distance).
    pub close_quarters: Option<Stat>,
    /// CO2 emitted, t.
    pub co2_t: Option<Stat>,
    /// Evaluation episodes.
    pub episodes: usize,
    /// Mean AFC of the arriving episodes above the `optimal` reference's arriving episodes on
    /// the same case, per cent (the sustainability gap; negative: less fuel). Over arrivals
    /// only, because an episode that ends before arriving (a collision, the time limit) stops
    /// burning: a policy that never arrives would look frugal. `null` without an `optimal`
    /// row or without arrivals on either side.
    #[serde(default)]
    pub fuel_above_optimal_pct: Option<f64>,
    /// The same against the `planner` reference's arriving episodes.
    #[serde(default)]
    pub fuel_above_planner_pct: Option<f64>,
    /// The closest approach to another vessel, nm.
    pub min_cpa_nm: Option<Stat>,
    /// The smallest closest approach of any episode, nm.
    #[serde(default)]
    pub min_cpa_worst_nm: Option<f64>,
    /// Episodes by how they ended (`arrival`, `time_limit`, `collision`, …).
    pub outcomes: BTreeMap<String, u64>,
    /// Learning methods only: the mean training return of the first quarter of each seed's
    /// training episodes, over seeds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training_early: Option<Option<Stat>>,
    /// Learning methods only: the same for the last quarter.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training_late: Option<Option<Stat>>,
    /// Learning methods only: each training seed's run time, s, over every resume (what one
    /// run costs; the plan's budget per run is its episodes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training_wall_s: Option<Vec<f64>>,
}

/// One fuel model's row of Table 1: means over the `n` splits, with their standard deviations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FuelScores {
    /// Seconds to fit the chosen setting (mean over the splits).
    pub fit_s: Option<f64>,
    /// Mean absolute error, t/h.
    pub mae: Option<f64>,
    pub mae_std: Option<f64>,
    /// Splits.
    pub n: usize,
    /// Seconds to predict the test rows.
    pub predict_s: Option<f64>,
    /// Coefficient of determination.
    pub r2: Option<f64>,
    pub r2_std: Option<f64>,
    /// Root mean squared error, t/h.
    pub rmse: Option<f64>,
    pub rmse_std: Option<f64>,
    /// The setting chosen on the validation split, per split (`given` without tuning).
    pub setting: Option<String>,
}

/// How, where and how long the plan ran.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Meta {
    /// The environment's GBDT on the test split: `mae`, `rmse` (t/h), `r2`.
    pub env_fuel_model_test: Value,
    /// The fuel rate the environment charges for sailing steadily at six speeds through water,
    /// with its model and with the physics formula: `scenario`, `rows` of `stw_kn`,
    /// `model_mt_per_h`, `physics_mt_per_h`.
    pub env_fuel_speed_curve: Value,
    /// The fuel split's sizes: `by`, `repeats`, `train`, `valid`, `test` rows.
    pub fuel_split: Value,
    pub machine: Machine,
    /// How busy the machine's cores were in this invocation.
    #[serde(default)]
    pub core_use: CoreUse,
    pub seaway_version: String,
    /// Each stage's own time, summed over the invocations that did its work.
    pub stage_wall_s: StageTimes,
    /// Worker threads of this invocation.
    pub threads: usize,
    /// The plan's title.
    pub title: String,
    /// Tracks the diffusion model trained on and held out.
    pub traffic_tracks: TrafficTracks,
    /// This invocation's wall time, s.
    pub wall_s: f64,
}

/// The machine an invocation ran on.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Machine {
    pub arch: String,
    /// Logical cores.
    pub cores: usize,
    /// The CPU's model name (`/proc/cpuinfo` on Linux).
    pub cpu: String,
    pub os: String,
}

/// CPU time against the cores' time (cores × wall time) of one invocation, and of its training
/// runs in worker processes; each `None` where it was not measured (no workers ran, or a
/// platform without `getrusage`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct CoreUse {
    /// CPU time of the invocation, its workers' included, s.
    pub cpu_s: Option<f64>,
    /// cores × wall time − CPU time: core-seconds no thread of the plan ran on.
    pub idle_core_s: Option<f64>,
    /// Wall time while the training runs went in worker processes, s.
    pub workers_wall_s: Option<f64>,
    /// Idle core-seconds over that time.
    pub workers_idle_core_s: Option<f64>,
}

/// Seconds of each stage's own work.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StageTimes {
    pub fuel: Option<f64>,
    /// Training runs at a time.
    pub jobs: usize,
    pub traffic: Option<f64>,
    /// Every training run's time, over every resume.
    pub training_runs: f64,
}

/// Tracks of the diffusion model's split.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrafficTracks {
    pub heldout: Value,
    pub train: Value,
}

/// The traffic model's quality table: per source (`generated`, and the `random_walk` and
/// `replay` baselines), `tracks`, `jsd_sog`, `jsd_step`, `jsd_turn`, `jsd_density` (lower is
/// closer to the held-out tracks), `land_fraction` and `nn_dist_nm` (to the training windows).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrafficQuality {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generated: Option<Value>,
    /// Held-out real tracks' nearest-neighbour distance to the training windows, nm.
    pub heldout_nn_dist_nm: Value,
    /// The lanes' margin the samples were kept in, nm (`null`: no lanes).
    pub lane_margin_nm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random_walk: Option<Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<Value>,
}

/// The machine this invocation runs on, for the report's set-up: the CPU's model name (from
/// `/proc/cpuinfo` on Linux), its logical cores, the OS and architecture.
pub fn machine() -> Machine {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "an unknown CPU".into());
    Machine {
        arch: std::env::consts::ARCH.into(),
        cores: std::thread::available_parallelism().map_or(0, |n| n.get()),
        cpu,
        os: std::env::consts::OS.into(),
    }
}

/// (episode, return) of every finished training episode of a run.
pub(crate) fn training_curve(csv: &Path) -> Result<Vec<(f64, f64)>> {
    let mut rd =
        csv::Reader::from_path(csv).with_context(|| format!("cannot read {}", csv.display()))?;
    let h = rd.headers()?.clone();
    let col = |n: &str| h.iter().position(|c| c == n);
    let (ie, ir) = (
        col("episode").context("episodes.csv without `episode`")?,
        col("return").context("episodes.csv without `return`")?,
    );
    let mut out = Vec::new();
    for (line, rec) in rd.records().enumerate() {
        let rec = rec.with_context(|| format!("{}: line {}", csv.display(), line + 2))?;
        let num = |i: usize| -> Result<f64> {
            rec.get(i)
                .and_then(|v| v.parse().ok())
                .with_context(|| format!("{}: line {}: not a number", csv.display(), line + 2))
        };
        out.push((num(ie)?, num(ir)?));
    }
    Ok(out)
}

/// Mean ± sd of `v`; `None` for no values.
pub(crate) fn stat(v: &[f64]) -> Option<Stat> {
    if v.is_empty() {
        return None;
    }
    let (mean, sd) = mean_std(v);
    Some(Stat {
        mean,
        n: v.len(),
        sd,
    })
}

/// Training reward early and late: per training seed, the mean return of the first and of the
/// last quarter of its training episodes, as mean ± sd over seeds (how fast and how far each
/// method learns; the paper's training-reward figure).
pub(crate) fn training_quarters(curves: &[Vec<(f64, f64)>]) -> (Option<Stat>, Option<Stat>) {
    let quarter = |cv: &[(f64, f64)], late: bool| {
        let q = (cv.len() / 4).max(1).min(cv.len());
        let part = if late { &cv[cv.len() - q..] } else { &cv[..q] };
        part.iter().map(|p| p.1).sum::<f64>() / part.len() as f64
    };
    let kept: Vec<&Vec<(f64, f64)>> = curves.iter().filter(|c| !c.is_empty()).collect();
    let early: Vec<f64> = kept.iter().map(|c| quarter(c, false)).collect();
    let late: Vec<f64> = kept.iter().map(|c| quarter(c, true)).collect();
    (stat(&early), stat(&late))
}

/// The per-method summary (mean ± sd over every evaluation episode of every training seed).
pub(crate) fn summarize(eps: &[EpisodeMetrics]) -> MethodSummary {
    let f = |g: &dyn Fn(&EpisodeMetrics) -> Option<f64>| {
        stat(&eps.iter().filter_map(g).collect::<Vec<_>>())
    };
    let mut outcomes = BTreeMap::new();
    for e in eps {
        *outcomes
            .entry(format!("{:?}", e.outcome).to_lowercase())
            .or_insert(0) += 1;
    }
    MethodSummary {
        afc: f(&|e| Some(e.afc)),
        afc_arrived: f(&|e| e.arrived.then_some(e.afc)),
        ar: f(&|e| Some(e.ar)),
        arrival_rate: f(&|e| Some(if e.arrived { 1.0 } else { 0.0 })),
        arrival_vs_deadline_min: f(&|e| e.arrival_vs_deadline_min),
        arrival_window_min: eps
            .iter()
            .filter_map(|e| e.arrival_vs_deadline_min)
            .fold(None, |w: Option<[f64; 2]>, t| {
                Some(w.map_or([t, t], |[lo, hi]| [lo.min(t), hi.max(t)]))
            }),
        ass: f(&|e| Some(e.ass)),
        close_quarters: f(&|e| Some(e.close_quarters.values().sum::<u32>() as f64)),
        co2_t: f(&|e| Some(e.co2_t)),
        episodes: eps.len(),
        fuel_above_optimal_pct: None,
        fuel_above_planner_pct: None,
        min_cpa_nm: f(&|e| e.min_cpa_nm),
        min_cpa_worst_nm: eps.iter().filter_map(|e| e.min_cpa_nm).reduce(f64::min),
        outcomes,
        training_early: None,
        training_late: None,
        training_wall_s: None,
    }
}

/// `metrics.json` from the stages' results and each case's episodes.
pub(crate) fn metrics_json(
    cfg: &ExperimentConfig,
    fuel: &Value,
    traffic: &Value,
    cases: &[CaseResult],
    wall_s: f64,
    stage_s: StageTimes,
    speed_curve: Value,
) -> Metrics {
    let mut m = Metrics {
        ablation: BTreeMap::new(),
        cases: BTreeMap::new(),
        fuel: fuel_scores(cfg, fuel),
        meta: Meta {
            env_fuel_model_test: fuel["env_model"]["test"].clone(),
            env_fuel_speed_curve: speed_curve,
            fuel_split: fuel["split"].clone(),
            machine: machine(),
            // Measured by the caller, around all of this.
            core_use: CoreUse::default(),
            seaway_version: env!("CARGO_PKG_VERSION").into(),
            stage_wall_s: stage_s,
            threads: rayon::current_num_threads(),
            title: cfg.title.clone(),
            traffic_tracks: TrafficTracks {
                heldout: traffic["heldout_tracks"].clone(),
                train: traffic["train_tracks"].clone(),
            },
            wall_s,
        },
        navigator: Value::Null,
        paper: Value::Null,
        traffic: traffic_quality(traffic),
    };
    for c in cases {
        let mut rows = BTreeMap::new();
        for r in &c.rows {
            let mut v = summarize(&r.episodes);
            if !r.curves.is_empty() {
                let (early, late) = training_quarters(&r.curves);
                v.training_early = Some(early);
                v.training_late = Some(late);
                v.training_wall_s = Some(r.run_wall_s.clone());
            }
            rows.insert(r.name.clone(), v);
        }
        fuel_gaps(&mut rows);
        let ab: BTreeMap<String, MethodSummary> = ABLATION
            .iter()
            .filter_map(|k| rows.get(*k).map(|v| (k.to_string(), v.clone())))
            .collect();
        if !ab.is_empty() {
            m.ablation.insert(c.key.clone(), ab);
        }
        m.cases.insert(c.key.clone(), rows);
    }
    let v = m.to_value();
    m.paper = crate::paper::findings(&v);
    if cfg
        .agents
        .methods
        .iter()
        .any(|k| k == crate::navigator::NAVIGATOR)
    {
        m.navigator = crate::navigator::claims(&v);
    }
    m
}

/// Each row's mean fuel of its arrivals against the `optimal` and `planner` references' of its
/// case.
fn fuel_gaps(rows: &mut BTreeMap<String, MethodSummary>) {
    let mean_afc = |k: &str| rows.get(k).and_then(|r| r.afc_arrived).map(|s| s.mean);
    let (opt, plan) = (mean_afc("optimal"), mean_afc("planner"));
    let pct = |afc: Option<f64>, base: Option<f64>| match (afc, base) {
        (Some(a), Some(b)) if b > 0.0 => Some(100.0 * (a - b) / b),
        _ => None,
    };
    for r in rows.values_mut() {
        let afc = r.afc_arrived.map(|s| s.mean);
        r.fuel_above_optimal_pct = pct(afc, opt);
        r.fuel_above_planner_pct = pct(afc, plan);
    }
}

impl Metrics {
    /// As written to `metrics.json`, for the report and the paper's findings to read.
    pub fn to_value(&self) -> Value {
        serde_json::to_value(self).expect("metrics serialise")
    }
}

/// Table 1's rows from the fuel stage's result.
fn fuel_scores(cfg: &ExperimentConfig, fuel: &Value) -> BTreeMap<String, FuelScores> {
    let mut out = BTreeMap::new();
    for r in fuel["models"].as_array().into_iter().flatten() {
        if let Some(n) = r["name"].as_str() {
            out.insert(
                n.into(),
                FuelScores {
                    fit_s: r["fit_s"].as_f64(),
                    mae: r["mae"].as_f64(),
                    mae_std: r["mae_std"].as_f64(),
                    n: cfg.fuel.repeats.max(1),
                    predict_s: r["predict_s"].as_f64(),
                    r2: r["r2"].as_f64(),
                    r2_std: r["r2_std"].as_f64(),
                    rmse: r["rmse"].as_f64(),
                    rmse_std: r["rmse_std"].as_f64(),
                    setting: r["setting"].as_str().map(String::from),
                },
            );
        }
    }
    out
}

/// The traffic stage's quality table, with the lanes' margin.
fn traffic_quality(traffic: &Value) -> TrafficQuality {
    let q = &traffic["quality"];
    let source = |k: &str| (!q[k].is_null()).then(|| q[k].clone());
    TrafficQuality {
        generated: source("generated"),
        heldout_nn_dist_nm: q["heldout_nn_dist_nm"].clone(),
        lane_margin_nm: traffic["lane_margin_nm"].as_f64(),
        random_walk: source("random_walk"),
        replay: source("replay"),
    }
}
