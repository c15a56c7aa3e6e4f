//! The experiment plan: the TOML file's schema (fuel, traffic and agent sections, each field with
//! its default), its validation with the field named in every error, and the embedded demo plan.

use crate::methods::method;
use crate::methods::METHODS;
use anyhow::bail;
use anyhow::Context;
use anyhow::Result;
use seaway_fuel::eval::SplitKind;
use seaway_fuel::models::ModelKind;
use seaway_sim::scenario::Scenario;
use seaway_traffic_model::sample::Lanes;
use serde::Deserialize;
use serde::Serialize;

/// The demo's plan: the whole pipeline on the embedded defaults with a small budget.
pub const DEMO_TOML: &str = include_str!("../../../experiments/demo.toml");

/// `--jobs 0`: one training process per core.
pub fn resolve_jobs(jobs: usize) -> usize {
    if jobs > 0 {
        jobs
    } else {
        cores()
    }
}

pub(crate) fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentConfig {
    pub title: String,
    pub seed: u64,
    pub fuel: FuelPlan,
    pub traffic: TrafficPlan,
    pub agents: AgentPlan,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FuelPlan {
    /// Generated fleet (`seaway fuel synth`).
    pub vessels: usize,
    pub days: f64,
    /// Table 1's models.
    pub models: Vec<String>,
    /// Choose each model's capacity on the validation split (as `fuel compare`).
    pub tune: bool,
    /// What Table 1's test set holds out (as `fuel compare --split`): `vessel-day`, `later` or
    /// `unseen`.
    pub split: SplitKind,
    /// Splits to average over.
    pub repeats: usize,
    /// Boosting rounds of the GBDTs.
    pub trees: usize,
    /// Stop boosting after this many rounds without validation improvement (0: never). A
    /// small fleet has a validation split of a few vessels, too few to stop on.
    pub early_stopping: usize,
    /// Test rows drawn in the predicted-against-actual figure.
    pub scatter_points: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrafficPlan {
    /// Embedded synthetic traffic of the default region the model learns from.
    pub hours: f64,
    pub vessels: usize,
    pub interval_min: f64,
    /// Points per trajectory T, gradient steps, held-out fraction of vessels.
    pub len: usize,
    pub steps: u64,
    pub holdout: f64,
    /// Tracks generated (DDIM) for the quality table.
    pub samples: usize,
    pub sampler_steps: usize,
    /// The denoiser sees where each window lies (`seaway traffic train --place`).
    pub place: bool,
    /// Samples kept near the training lanes (`seaway traffic sample --lane-margin-nm`): `auto`,
    /// a distance in nm, or absent / `off` for none. Absent from the settings when absent, so
    /// plans written before it keep their finished stages.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lanes: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentPlan {
    /// Of crl, cl_abddqn, cl_a2c, ddpg, crl_wo_cl (the paper's), crl_potential (CRL trained
    /// with potential-based progress) and pilot (seaway's navigator: PPO correcting the
    /// least-fuel plan).
    pub methods: Vec<String>,
    /// Built-in cases or scenario files.
    pub cases: Vec<String>,
    /// Training budget per run, finished episodes.
    pub episodes: u64,
    /// Training seeds: one run per method, case and seed.
    pub seeds: Vec<u64>,
    /// Traffic seeds each trained policy (and each reference policy) is evaluated on.
    pub eval_seeds: u64,
    /// The environment calls the trained GBDT (the paper's set-up) instead of the physics formula.
    pub fuel_model: bool,
    /// Environment copies per run (default: each algorithm's own).
    pub envs: Option<usize>,
    /// Of the vessels present at a time, this many come from the diffusion model's samples
    /// (`traffic/generated.parquet`, placed at seeded random times) and the rest from the
    /// embedded traffic; 0: embedded traffic only.
    pub generated_vessels: usize,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        Self {
            title: "seaway: the paper's experiments".into(),
            seed: 0,
            fuel: FuelPlan::default(),
            traffic: TrafficPlan::default(),
            agents: AgentPlan::default(),
        }
    }
}

impl Default for FuelPlan {
    fn default() -> Self {
        // A year of a hundred ships (876,000 hourly records) and three draws of the split for
        // the spread. On the 300 × 730-day fleet of `fuel synth`'s defaults (5.26 M records),
        // generating it and comparing the SVR alone took 19 min of 2 cores, and the tree
        // models' fits (four tuned settings each) grow with the rows.
        Self {
            vessels: 100,
            days: 365.0,
            models: ["svr", "mlp", "et", "lgbm", "rf", "gbdt"]
                .map(String::from)
                .to_vec(),
            tune: true,
            split: SplitKind::VesselDay,
            repeats: 3,
            trees: 300,
            early_stopping: 20,
            scatter_points: 2000,
        }
    }
}

impl TrafficPlan {
    /// The `lanes` setting as the sampler takes it.
    pub fn lanes(&self) -> Result<Lanes> {
        match &self.lanes {
            None => Ok(Lanes::Off),
            Some(l) => Lanes::parse(l).map_err(|e| anyhow::anyhow!("traffic.lanes: {e}")),
        }
    }
}

impl Default for TrafficPlan {
    fn default() -> Self {
        Self {
            hours: 48.0,
            vessels: 300,
            interval_min: 10.0,
            len: 64,
            steps: 9000,
            holdout: 0.3,
            samples: 300,
            sampler_steps: 50,
            place: true,
            lanes: None,
        }
    }
}

impl Default for AgentPlan {
    fn default() -> Self {
        Self {
            methods: METHODS.iter().map(|m| m.name.to_string()).collect(),
            cases: ["case1", "case2", "case3"].map(String::from).to_vec(),
            episodes: 1000,
            seeds: vec![0, 1, 2],
            eval_seeds: 5,
            fuel_model: true,
            envs: None,
            generated_vessels: 100,
        }
    }
}

impl ExperimentConfig {
    /// A plan from its file: TOML, or a results folder's `config.json` (the resolved plan),
    /// which runs again as it is.
    pub fn read(path: &std::path::Path) -> Result<ExperimentConfig> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let source = path.display().to_string();
        if path.extension().is_some_and(|e| e == "json") {
            let c: ExperimentConfig =
                serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
            c.validate().with_context(|| source.clone())?;
            Ok(c)
        } else {
            ExperimentConfig::parse(&text, &source)
        }
    }

    pub fn parse(text: &str, source: &str) -> Result<ExperimentConfig> {
        let c: ExperimentConfig =
            toml::from_str(text).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
        c.validate().with_context(|| source.to_string())?;
        Ok(c)
    }

    fn validate(&self) -> Result<()> {
        for m in &self.agents.methods {
            method(m)?;
        }
        for m in &self.fuel.models {
            ModelKind::parse(m).with_context(|| {
                format!("fuel.models: `{m}` is not one of gbdt, lgbm, rf, et, svr, mlp")
            })?;
        }
        for c in &self.agents.cases {
            Scenario::load(c).with_context(|| format!("agents.cases: `{c}`"))?;
        }
        let a = &self.agents;
        if a.episodes == 0 || a.seeds.is_empty() || a.eval_seeds == 0 {
            bail!("agents: episodes, seeds and eval_seeds need at least one each");
        }
        for c in &a.cases {
            let total = Scenario::load(c)?.traffic.vessels;
            if a.generated_vessels > total {
                bail!(
                    "agents.generated_vessels: {} is more than the {total} vessels of `{c}`",
                    a.generated_vessels
                );
            }
        }
        let f = &self.fuel;
        if f.vessels < 10 || !(f.days > 0.0) || f.repeats == 0 || f.trees == 0 {
            bail!("fuel: at least 10 vessels, a positive number of days, repeats and trees");
        }
        // Found here rather than stages later, after the work before them.
        if f.days < seaway_fuel::synth::MIN_DAYS {
            bail!(
                "fuel.days: {} is less than one hour of hourly records",
                f.days
            );
        }
        if f.scatter_points == 0 {
            bail!("fuel.scatter_points: the figure needs at least 1");
        }
        if a.envs == Some(0) {
            bail!("agents.envs: at least 1 environment copy");
        }
        let t = &self.traffic;
        if t.len < 4 || t.steps == 0 || t.samples == 0 || !(0.0..1.0).contains(&t.holdout) {
            bail!("traffic: len at least 4, steps and samples at least 1, holdout in [0, 1)");
        }
        if !(t.hours > 0.0 && t.interval_min > 0.0) || t.vessels == 0 {
            bail!("traffic: hours, interval_min and vessels must be positive");
        }
        use seaway_ais::synth::{MAX_HOURS, MAX_VESSELS};
        if t.hours > MAX_HOURS || t.vessels > MAX_VESSELS {
            bail!("traffic: at most {MAX_HOURS} hours (a year) and {MAX_VESSELS} vessels of embedded traffic");
        }
        if t.sampler_steps == 0 {
            bail!("traffic.sampler_steps: the fast sampler needs at least 1 step");
        }
        t.lanes()?;
        Ok(())
    }
}
