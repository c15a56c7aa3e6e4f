//! Training runs: a run folder with the resolved configuration, per-episode metrics, atomic
//! checkpoints and resumption.
//!
//! ```text
//! runs/NAME/
//!   config.json      the resolved run: algorithm, scenario (in full), curriculum, budgets, seed
//!   episodes.csv     one row per finished episode, in order
//!   checkpoint       names the latest checkpoint folder (written atomically, after the folder)
//!   ckpt-000042/     model.bpk, optim.bpk, state.json (updates, env steps, episode counters)
//! ```
//!
//! A checkpoint is taken after every `checkpoint_every` updates, but no sooner than
//! [`CHECKPOINT_MIN_S`] after the last one (the first due update of an invocation and the last
//! update of the run always write one). Resuming loads the latest one,
//! cuts `episodes.csv` back to the episodes that checkpoint had counted (rows of a killed
//! rollout would otherwise be counted twice) and starts fresh episodes from the saved episode
//! counters, so no episode is counted twice or lost.

use crate::bdq::{Bdq, BdqConfig};
use crate::ddpg::{Ddpg, DdpgConfig};
use crate::nets::NetConfig;
use crate::ppo::{optimiser, update_rng, Ppo, PpoConfig, RunningStat};
use crate::replay::iter_rng;
use burn::module::Module;
use seaway_core::io::write_atomic;
use seaway_sim::env::{EnvError, EpisodeMetrics, NavEnv, World};
use seaway_sim::gym::Env;
use seaway_sim::scenario::Scenario;
use seaway_sim::vec_env::{Envs, Finished};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("{path}: {msg}")]
    File { path: PathBuf, msg: String },
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error("{0}")]
    Config(String),
}

impl From<seaway_core::checkpoint::CheckpointError> for TrainError {
    fn from(e: seaway_core::checkpoint::CheckpointError) -> Self {
        TrainError::File {
            path: e.path,
            msg: e.msg,
        }
    }
}

fn file_err(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::File {
        path: path.to_path_buf(),
        msg: e.to_string(),
    }
}

/// Everything that defines a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    pub algo: Algo,
    /// The paper's curriculum ω(e); off gives "CRL w/o CL" (ω fixed at ω_f).
    pub curriculum: bool,
    /// Stop after this many finished episodes.
    pub episodes: u64,
    pub seed: u64,
    /// Updates between checkpoints (at most one per [`CHECKPOINT_MIN_S`]).
    pub checkpoint_every: u64,
    /// The algorithm's settings.
    pub agent: AgentConfig,
    pub net: NetConfig,
    /// The scenario as resolved (a built-in case or a file), in full.
    pub scenario: Scenario,
    /// A trained fuel model the environment calls every step, a file inside the run folder
    /// (copied there by [`attach_fuel_model`], so a run stays self-contained); the physics
    /// formula when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fuel_model: Option<String>,
    /// [`seaway_sim::ENV_VERSION`] when the run was set up (1 for runs written before the field).
    #[serde(default = "env_version_before_the_field")]
    pub env_version: u32,
}

fn env_version_before_the_field() -> u32 {
    1
}

/// The settings of one of the four algorithms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum AgentConfig {
    Ppo(PpoConfig),
    A2c(PpoConfig),
    Ddpg(DdpgConfig),
    Abddqn(BdqConfig),
}

impl AgentConfig {
    pub fn n_envs(&self) -> usize {
        match self {
            AgentConfig::Ppo(c) | AgentConfig::A2c(c) => c.n_envs,
            AgentConfig::Ddpg(c) => c.n_envs,
            AgentConfig::Abddqn(c) => c.n_envs,
        }
    }

    /// The discount factor the agent maximises its return under.
    pub fn gamma(&self) -> f64 {
        match self {
            AgentConfig::Ppo(c) | AgentConfig::A2c(c) => c.gamma,
            AgentConfig::Ddpg(c) => c.gamma,
            AgentConfig::Abddqn(c) => c.gamma,
        }
    }
}

/// A trainable agent of any of the four algorithms.
pub enum Agent {
    /// PPO or A2C (the same actor-critic code).
    Pg(Box<Ppo>),
    Ddpg(Box<Ddpg>),
    Bdq(Box<Bdq>),
}

impl Agent {
    pub fn new(cfg: &AgentConfig, net: NetConfig, seed: u64) -> Agent {
        match cfg {
            AgentConfig::Ppo(c) | AgentConfig::A2c(c) => {
                Agent::Pg(Box::new(Ppo::new(c.clone(), net, 2, seed)))
            }
            AgentConfig::Ddpg(c) => Agent::Ddpg(Box::new(Ddpg::new(c.clone(), net, 2, seed))),
            AgentConfig::Abddqn(c) => Agent::Bdq(Box::new(Bdq::new(c.clone(), net, seed))),
        }
    }

    /// Greedy actions in the unit box.
    pub fn greedy(&self, states: &[f32], images: &[f32]) -> Vec<f32> {
        match self {
            Agent::Pg(a) => a.greedy(states, images),
            Agent::Ddpg(a) => a.greedy(states, images),
            Agent::Bdq(a) => a.greedy(states, images),
        }
    }

    pub fn net(&self) -> NetConfig {
        match self {
            Agent::Pg(a) => a.net,
            Agent::Ddpg(a) => a.net,
            Agent::Bdq(a) => a.net,
        }
    }

    /// One iteration (a rollout and its update, or a block of off-policy steps); returns the
    /// environment steps taken.
    fn iterate(
        &mut self,
        envs: &mut Envs,
        seed: u64,
        k: u64,
        on_finished: &mut dyn FnMut(&Finished),
    ) -> Result<u64, EnvError> {
        match self {
            Agent::Pg(a) => {
                let mut rng = update_rng(seed, k);
                let r = a.collect(envs, &mut rng, &mut *on_finished)?;
                a.update(&r, &mut rng);
                let steps = r.log_probs.len() as u64;
                a.recycle(r);
                Ok(steps)
            }
            Agent::Ddpg(a) => {
                let mut rng = iter_rng(seed, k);
                let n = a.cfg.iteration_steps;
                a.run(envs, n, &mut rng, on_finished)?;
                Ok((n * envs.len()) as u64)
            }
            Agent::Bdq(a) => {
                let mut rng = iter_rng(seed, k);
                let n = a.cfg.iteration_steps;
                a.run(envs, n, &mut rng, on_finished)?;
                Ok((n * envs.len()) as u64)
            }
        }
    }

    /// Writes every network and optimiser state into `dir`.
    fn save(&self, dir: &Path) -> Result<(), TrainError> {
        fn m<M: Module>(x: &M, p: PathBuf) -> Result<(), TrainError> {
            x.clone()
                .save_file(&p)
                .map_err(|e| file_err(&p, format!("{e:?}")))
        }
        fn o(x: &burn::optim::ModuleOptimizer, p: PathBuf) -> Result<(), TrainError> {
            x.save(&p).map_err(|e| file_err(&p, format!("{e:?}")))
        }
        match self {
            Agent::Pg(a) => {
                m(&a.model, dir.join("model.bpk"))?;
                o(&a.optim, dir.join("optim.bpk"))
            }
            Agent::Ddpg(a) => {
                let (ac, cr, at, ct) = a.networks();
                m(ac, dir.join("actor.bpk"))?;
                m(cr, dir.join("critic.bpk"))?;
                m(at, dir.join("actor_target.bpk"))?;
                m(ct, dir.join("critic_target.bpk"))?;
                o(&a.opt_actor, dir.join("optim_actor.bpk"))?;
                o(&a.opt_critic, dir.join("optim_critic.bpk"))
            }
            Agent::Bdq(a) => {
                let (q, qt) = a.networks();
                m(q, dir.join("q.bpk"))?;
                m(qt, dir.join("q_target.bpk"))?;
                o(&a.optim, dir.join("optim.bpk"))
            }
        }
    }

    fn load(&mut self, dir: &Path) -> Result<(), TrainError> {
        fn m<M: Module>(x: M, p: PathBuf) -> Result<M, TrainError> {
            x.try_load_file(&p)
                .map_err(|e| file_err(&p, format!("{e:?}")))
        }
        fn o(
            fresh: burn::optim::ModuleOptimizer,
            p: PathBuf,
        ) -> Result<burn::optim::ModuleOptimizer, TrainError> {
            fresh.load(&p).map_err(|e| file_err(&p, format!("{e:?}")))
        }
        match self {
            Agent::Pg(a) => {
                a.model = m(a.model.clone(), dir.join("model.bpk"))?;
                a.optim = o(optimiser(&a.cfg), dir.join("optim.bpk"))?;
            }
            Agent::Ddpg(a) => {
                let (ac, cr, at, ct) = a.networks();
                let ac = m(ac.clone(), dir.join("actor.bpk"))?;
                let cr = m(cr.clone(), dir.join("critic.bpk"))?;
                let at = m(at.clone(), dir.join("actor_target.bpk"))?;
                let ct = m(ct.clone(), dir.join("critic_target.bpk"))?;
                a.set_networks(ac, cr, at, ct);
                a.opt_actor = o(
                    burn::optim::AdamConfig::new().init(),
                    dir.join("optim_actor.bpk"),
                )?;
                a.opt_critic = o(
                    burn::optim::AdamConfig::new().init(),
                    dir.join("optim_critic.bpk"),
                )?;
            }
            Agent::Bdq(a) => {
                let (q, qt) = a.networks();
                let q = m(q.clone(), dir.join("q.bpk"))?;
                let qt = m(qt.clone(), dir.join("q_target.bpk"))?;
                a.set_networks(q, qt);
                a.optim = o(burn::optim::AdamConfig::new().init(), dir.join("optim.bpk"))?;
            }
        }
        Ok(())
    }

    /// Counters that schedules depend on (reward statistics, exploration steps).
    fn export_state(&self, st: &mut RunState) {
        match self {
            Agent::Pg(a) => st.return_stat = a.return_stat,
            Agent::Ddpg(a) => st.agent_steps = a.steps(),
            Agent::Bdq(a) => st.agent_steps = a.steps,
        }
    }
    fn import_state(&mut self, st: &RunState) {
        match self {
            Agent::Pg(a) => a.return_stat = st.return_stat,
            Agent::Ddpg(a) => a.set_steps(st.agent_steps),
            Agent::Bdq(a) => a.steps = st.agent_steps,
        }
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    /// Environment steps the off-policy agents have taken (their ε and learning-start
    /// schedules run on it).
    #[serde(default)]
    pub agent_steps: u64,
    pub updates: u64,
    /// Reward-normalisation statistics of the agent at the checkpoint.
    #[serde(default)]
    pub return_stat: RunningStat,
    pub env_steps: u64,
    pub episodes_finished: u64,
    pub episodes_started: u64,
    pub wall_s: f64,
}

/// The default PPO settings of a training run on the navigation task.
pub fn default_nav_ppo() -> PpoConfig {
    PpoConfig {
        n_envs: 8,
        n_steps: 128,
        batch_size: 256,
        epochs: 4,
        learning_rate: 3e-4,
        gamma: 0.99,
        // A little entropy keeps the policy exploring past the first coast it meets.
        ent_coef: 0.005,
        log_std_init: -0.5,
        normalize_reward: true,
        ..PpoConfig::default()
    }
}

/// The four learning algorithms, by their names in `--algo` and a run's `config.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Algo {
    /// PPO: the paper's CRL with the curriculum on, "CRL w/o CL" without.
    Ppo,
    /// A2C: PPO's code with one epoch on the whole rollout (CL-A2C).
    A2c,
    Ddpg,
    /// The action-branching dueling double DQN (CL-ABDDQN).
    Abddqn,
}

impl Algo {
    pub const ALL: [Algo; 4] = [Algo::Ppo, Algo::A2c, Algo::Ddpg, Algo::Abddqn];

    pub fn name(self) -> &'static str {
        match self {
            Algo::Ppo => "ppo",
            Algo::A2c => "a2c",
            Algo::Ddpg => "ddpg",
            Algo::Abddqn => "abddqn",
        }
    }

    /// The algorithm named `s`, or an error that lists the names.
    pub fn parse(s: &str) -> Result<Algo, TrainError> {
        Algo::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| {
                TrainError::Config(format!("--algo {s}: not one of ppo, a2c, ddpg, abddqn"))
            })
    }
}

impl std::fmt::Display for Algo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The default settings of `algo` on the navigation task.
pub fn default_nav_config(algo: Algo) -> AgentConfig {
    match algo {
        Algo::Ppo => AgentConfig::Ppo(default_nav_ppo()),
        Algo::A2c => AgentConfig::A2c(PpoConfig {
            log_std_init: -0.5,
            normalize_reward: true,
            ..PpoConfig::a2c(8)
        }),
        // The off-policy agents learn from replay, and on 2 cores their gradient steps through
        // the image network, not the environment, set the pace: one step of 64 transitions
        // per 32 environment steps (2 replayed samples per new one) keeps a 1,000-episode run
        // to a time like PPO's (docs/notes/agents.md).
        Algo::Ddpg => AgentConfig::Ddpg(DdpgConfig {
            n_envs: 8,
            batch_size: 64,
            steps_per_update: 32,
            ..DdpgConfig::default()
        }),
        Algo::Abddqn => AgentConfig::Abddqn(BdqConfig {
            n_envs: 8,
            batch_size: 64,
            steps_per_update: 32,
            ..BdqConfig::default()
        }),
    }
}

/// Changes to an algorithm's navigation defaults (`seaway train`'s flags, a plan's
/// `agents.envs`); `None` keeps the default.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// Environment copies stepped together.
    pub envs: Option<usize>,
    /// Steps per copy between updates (PPO, A2C), or between checkpoints (DDPG, ABDDQN).
    pub n_steps: Option<usize>,
    pub batch_size: Option<usize>,
    /// PPO and A2C only.
    pub epochs: Option<usize>,
    pub learning_rate: Option<f64>,
    pub gamma: Option<f64>,
}

/// `--gamma` (of `train` and `eval`): a discount factor in (0, 1].
pub fn check_gamma(gamma: Option<f64>) -> Result<(), TrainError> {
    match gamma {
        Some(g) if !seaway_sim::reward::valid_discount(g) => Err(TrainError::Config(format!(
            "--gamma must be in (0, 1], got {g}"
        ))),
        _ => Ok(()),
    }
}

/// `algo`'s navigation defaults with `o` applied, each override checked (named by its flag).
pub fn nav_config(algo: Algo, o: &Overrides) -> Result<AgentConfig, TrainError> {
    check_gamma(o.gamma)?;
    // NaN would not even survive the run's config.json (JSON has no NaN), and 0 learns nothing.
    if let Some(lr) = o.learning_rate {
        if !(lr > 0.0 && lr.is_finite()) {
            return Err(TrainError::Config(format!(
                "--learning-rate must be positive and finite, got {lr}"
            )));
        }
    }
    let mut agent = default_nav_config(algo);
    match &mut agent {
        AgentConfig::Ppo(c) | AgentConfig::A2c(c) => on_policy_overrides(algo, o, c)?,
        AgentConfig::Ddpg(c) => off_policy_overrides(
            algo,
            o,
            [&mut c.n_envs, &mut c.iteration_steps, &mut c.batch_size],
            [&mut c.learning_rate, &mut c.gamma],
        )?,
        AgentConfig::Abddqn(c) => off_policy_overrides(
            algo,
            o,
            [&mut c.n_envs, &mut c.iteration_steps, &mut c.batch_size],
            [&mut c.learning_rate, &mut c.gamma],
        )?,
    }
    Ok(agent)
}

fn on_policy_overrides(algo: Algo, o: &Overrides, c: &mut PpoConfig) -> Result<(), TrainError> {
    let set = |slot: &mut usize, v: Option<usize>| *slot = v.unwrap_or(*slot);
    set(&mut c.n_envs, o.envs);
    set(&mut c.n_steps, o.n_steps);
    set(&mut c.epochs, o.epochs);
    c.learning_rate = o.learning_rate.unwrap_or(c.learning_rate);
    c.gamma = o.gamma.unwrap_or(c.gamma);
    c.batch_size = match (o.batch_size, algo) {
        (Some(v), _) => v,
        // A2C steps once on the whole rollout.
        (None, Algo::A2c) => c.n_steps * c.n_envs,
        (None, _) => c.batch_size,
    };
    if c.n_envs == 0 || c.n_steps == 0 || c.batch_size == 0 || c.epochs == 0 {
        return Err(TrainError::Config(
            "--envs, --n-steps, --batch-size and --epochs must be at least 1".into(),
        ));
    }
    Ok(())
}

/// The overrides DDPG and the branching DQN share (their settings differ, these five fields do
/// not): copies, steps between checkpoints and batch size; learning rate and γ.
fn off_policy_overrides(
    algo: Algo,
    o: &Overrides,
    [n_envs, iteration_steps, batch_size]: [&mut usize; 3],
    [learning_rate, gamma]: [&mut f64; 2],
) -> Result<(), TrainError> {
    if o.epochs.is_some() {
        return Err(TrainError::Config(format!(
            "--epochs does not apply to --algo {algo}"
        )));
    }
    *n_envs = o.envs.unwrap_or(*n_envs);
    *iteration_steps = o.n_steps.unwrap_or(*iteration_steps);
    *batch_size = o.batch_size.unwrap_or(*batch_size);
    *learning_rate = o.learning_rate.unwrap_or(*learning_rate);
    *gamma = o.gamma.unwrap_or(*gamma);
    if *n_envs == 0 || *iteration_steps == 0 || *batch_size == 0 {
        return Err(TrainError::Config(
            "--envs, --n-steps and --batch-size must be at least 1".into(),
        ));
    }
    Ok(())
}

/// The scenario as a run in `dir` trains it: without the curriculum, ω stays at ω_f; with the
/// run's fuel model when it has one.
pub fn run_world(cfg: &RunConfig, dir: &Path) -> Result<Arc<World>, TrainError> {
    let mut s = cfg.scenario.clone();
    if !cfg.curriculum {
        s.curriculum = s.curriculum.fixed();
    }
    Ok(match run_fuel_model(cfg, dir)? {
        Some(m) => World::with_fuel(s, Box::new(m))?,
        None => World::new(s)?,
    })
}

/// The run's fuel model, loaded, when it has one.
pub fn run_fuel_model(
    cfg: &RunConfig,
    dir: &Path,
) -> Result<Option<seaway_fuel::models::TrainedModel>, TrainError> {
    match &cfg.fuel_model {
        None => Ok(None),
        Some(name) => {
            let p = dir.join(name);
            seaway_fuel::models::TrainedModel::load(&p)
                .map(Some)
                .map_err(|e| file_err(&p, e))
        }
    }
}

/// Copies a trained fuel model into the run folder `dir` (atomically) and returns the name to
/// put in [`RunConfig::fuel_model`]. The model is loaded first, so a bad file is refused here.
pub fn attach_fuel_model(dir: &Path, model: &Path) -> Result<String, TrainError> {
    seaway_fuel::models::TrainedModel::load(model).map_err(|e| file_err(model, e))?;
    let bytes = std::fs::read(model).map_err(|e| file_err(model, e))?;
    let name = "fuel_model.json";
    write_atomic(dir.join(name), &bytes).map_err(|e| file_err(&dir.join(name), e))?;
    Ok(name.into())
}

/// The paper's network for a scenario's observation (its state size and image side).
pub fn net_for(scenario: &Scenario) -> NetConfig {
    let o = &scenario.observation;
    NetConfig::new(scenario.state_dim(), Some([3, o.pixels, o.pixels]))
}

/// A fresh run configuration for `scenario`.
pub fn new_run_config(
    algo: Algo,
    scenario: Scenario,
    curriculum: bool,
    episodes: u64,
    seed: u64,
    agent: AgentConfig,
) -> Result<RunConfig, TrainError> {
    Ok(RunConfig {
        algo,
        curriculum,
        episodes,
        seed,
        checkpoint_every: 1,
        agent,
        net: net_for(&scenario),
        scenario,
        fuel_model: None,
        env_version: seaway_sim::ENV_VERSION,
    })
}

const CSV_HEADER: &str = "episode,copy,seed,curriculum_e,omega_nm,return,length,outcome,arrived,afc_t,ass,co2_t,min_cpa_nm,arrival_vs_deadline_min,env_steps,wall_s";

fn csv_row(k: u64, f: &Finished, omega: f64, env_steps: u64, wall_s: f64) -> String {
    let m = f.metrics.as_ref();
    let opt = |v: Option<f64>| v.map(|x| format!("{x:.4}")).unwrap_or_default();
    format!(
        "{k},{},{},{},{omega:.4},{:.6},{},{},{},{},{},{},{},{},{env_steps},{wall_s:.2}",
        f.copy,
        f.seed,
        f.episode_index,
        f.episode_return,
        f.length,
        m.map(|m| format!("{:?}", m.outcome).to_lowercase())
            .unwrap_or_else(|| if f.terminated {
                "terminated"
            } else {
                "truncated"
            }
            .into()),
        m.map(|m| m.arrived).unwrap_or(false),
        opt(m.map(|m| m.afc)),
        opt(m.map(|m| m.ass)),
        opt(m.map(|m| m.co2_t)),
        opt(m.and_then(|m| m.min_cpa_nm)),
        opt(m.and_then(|m| m.arrival_vs_deadline_min)),
    )
}

/// What a caller hears while a run trains.
pub trait Progress {
    fn episode(&mut self, _k: u64, _f: &Finished) {}
    fn update(&mut self, _state: &RunState) {}
}

impl Progress for () {}

/// Trains `dir` from its config (fresh) or from its latest checkpoint (resume).
pub fn train(
    dir: &Path,
    resume: bool,
    progress: &mut dyn Progress,
) -> Result<RunState, TrainError> {
    let cfg_path = dir.join("config.json");
    let cfg: RunConfig = {
        let t = std::fs::read_to_string(&cfg_path).map_err(|e| file_err(&cfg_path, e))?;
        serde_json::from_str(&t).map_err(|e| file_err(&cfg_path, e))?
    };
    if resume && cfg.env_version != seaway_sim::ENV_VERSION {
        return Err(file_err(
            &cfg_path,
            format!(
                "the run was trained in environment version {}, this seaway steps version {}; \
                 train it afresh (its episodes would not continue the same dynamics)",
                cfg.env_version,
                seaway_sim::ENV_VERSION
            ),
        ));
    }
    let world = run_world(&cfg, dir)?;
    let mut agent = Agent::new(&cfg.agent, cfg.net, cfg.seed);
    let mut state = RunState::default();
    let csv_path = dir.join("episodes.csv");
    if resume {
        if let Some(ck) = latest_checkpoint(dir)? {
            state = load_checkpoint(&ck, &mut agent)?;
        }
        truncate_csv(&csv_path, state.episodes_finished)?;
    } else {
        write_atomic(&csv_path, format!("{CSV_HEADER}\n").as_bytes())
            .map_err(|e| file_err(&csv_path, e))?;
    }
    let mut csv = std::fs::OpenOptions::new()
        .append(true)
        .open(&csv_path)
        .map_err(|e| file_err(&csv_path, e))?;
    let w = world.clone();
    let mut envs = Envs::new(
        cfg.agent.n_envs(),
        || Ok(Box::new(NavEnv::new(w.clone())?) as Box<dyn Env>),
        cfg.seed.wrapping_mul(1_000_003),
        state.episodes_finished,
        state.episodes_started,
    )?;
    let t0 = std::time::Instant::now();
    let wall0 = state.wall_s;
    let mut last_checkpoint: Option<std::time::Instant> = None;
    while state.episodes_finished < cfg.episodes {
        let mut rows = Vec::new();
        let mut finished_now = state.episodes_finished;
        // Every finished episode gets its row (the last iteration may finish a few beyond the
        // budget), so rows and the episode counter always agree.
        let steps = agent.iterate(&mut envs, cfg.seed, state.updates, &mut |f| {
            rows.push((finished_now, f.clone()));
            finished_now += 1;
        })?;
        let steps_now = state.env_steps + steps;
        let wall = wall0 + t0.elapsed().as_secs_f64();
        for (k, f) in &rows {
            // The world's curriculum is already fixed at ω_f when the run has none.
            let omega = world.scenario.curriculum.omega_nm(f.episode_index);
            writeln!(csv, "{}", csv_row(*k, f, omega, steps_now, wall))
                .map_err(|e| file_err(&csv_path, e))?;
            progress.episode(*k, f);
        }
        csv.flush().map_err(|e| file_err(&csv_path, e))?;
        state.updates += 1;
        state.env_steps = steps_now;
        state.episodes_finished = envs.episodes_finished;
        state.episodes_started = envs.episodes_started;
        state.wall_s = wall0 + t0.elapsed().as_secs_f64();
        agent.export_state(&mut state);
        progress.update(&state);
        let due = state.updates % cfg.checkpoint_every.max(1) == 0
            && last_checkpoint.is_none_or(|t| t.elapsed().as_secs_f64() >= CHECKPOINT_MIN_S);
        if due || state.episodes_finished >= cfg.episodes {
            save_checkpoint(dir, &agent, &state)?;
            last_checkpoint = Some(std::time::Instant::now());
        }
    }
    Ok(state)
}

/// The least training time between two checkpoints, s. Checkpoints change no result (a resumed
/// run continues as the uninterrupted one would), only how much a kill loses; written after
/// every update, CL-A2C's runs (an update per 40 steps) wrote 4,725 checkpoints of 13 MB each,
/// with an fsync apiece, and spent more of their time waiting on the disk than training.
pub const CHECKPOINT_MIN_S: f64 = 30.0;

fn latest_checkpoint(dir: &Path) -> Result<Option<PathBuf>, TrainError> {
    Ok(seaway_core::checkpoint::latest(dir)?)
}

/// Writes `ckpt-NNNNNN/` (networks, optimisers, `state.json`) and makes it the latest.
pub fn save_checkpoint(dir: &Path, agent: &Agent, state: &RunState) -> Result<(), TrainError> {
    let name = format!("ckpt-{:06}", state.updates);
    seaway_core::checkpoint::commit(dir, &name, |tmp| {
        agent.save(tmp)?;
        let st = serde_json::to_vec_pretty(state).expect("state serialises");
        write_atomic(tmp.join("state.json"), &st).map_err(|e| file_err(tmp, e))
    })
}

/// A checkpoint folder's `state.json`.
fn read_state(ck: &Path) -> Result<RunState, TrainError> {
    let sp = ck.join("state.json");
    serde_json::from_str(&std::fs::read_to_string(&sp).map_err(|e| file_err(&sp, e))?)
        .map_err(|e| file_err(&sp, e))
}

/// Whether the run folder's latest checkpoint holds network weights (`*.bpk`): a packed
/// record (`seaway experiment --pack`) keeps only each checkpoint's `state.json`.
pub fn has_weights(dir: &Path) -> bool {
    let Ok(Some(ck)) = latest_checkpoint(dir) else {
        return false;
    };
    std::fs::read_dir(ck).is_ok_and(|rd| {
        rd.flatten()
            .any(|e| e.path().extension().is_some_and(|x| x == "bpk"))
    })
}

/// The state of a run folder's latest checkpoint (`None` before the first).
pub fn latest_state(dir: &Path) -> Result<Option<RunState>, TrainError> {
    latest_checkpoint(dir)?
        .map(|ck| read_state(&ck))
        .transpose()
}

fn load_checkpoint(ck: &Path, agent: &mut Agent) -> Result<RunState, TrainError> {
    let st = read_state(ck)?;
    agent.load(ck)?;
    agent.import_state(&st);
    Ok(st)
}

/// Keeps the header and the first `n` complete rows.
fn truncate_csv(path: &Path, n: u64) -> Result<(), TrainError> {
    let text = std::fs::read_to_string(path).map_err(|e| file_err(path, e))?;
    let mut out = String::new();
    let mut lines = text.split_inclusive('\n');
    if let Some(h) = lines.next() {
        out.push_str(h);
    }
    for l in lines.take(n as usize) {
        if l.ends_with('\n') {
            out.push_str(l);
        }
    }
    write_atomic(path, out.as_bytes()).map_err(|e| file_err(path, e))
}

/// A trained run, loaded for acting.
pub struct TrainedRun {
    pub config: RunConfig,
    pub agent: Agent,
    pub state: RunState,
}

/// Loads a run's latest checkpoint.
pub fn load_run(dir: &Path) -> Result<TrainedRun, TrainError> {
    let cfg_path = dir.join("config.json");
    let config: RunConfig = serde_json::from_str(
        &std::fs::read_to_string(&cfg_path).map_err(|e| file_err(&cfg_path, e))?,
    )
    .map_err(|e| file_err(&cfg_path, e))?;
    let mut agent = Agent::new(&config.agent, config.net, config.seed);
    let ck = latest_checkpoint(dir)?.ok_or_else(|| TrainError::File {
        path: dir.to_path_buf(),
        msg: "no checkpoint yet (train first, or wait for the first update)".into(),
    })?;
    let state = load_checkpoint(&ck, &mut agent)?;
    Ok(TrainedRun {
        config,
        agent,
        state,
    })
}

/// The greedy policy of a run on `world`, one episode per seed, at curriculum index `episode`;
/// with `discount`, each episode's `discounted_ar` as well.
pub fn evaluate(
    agent: &Agent,
    world: Arc<World>,
    seeds: &[u64],
    episode: u64,
    discount: Option<f64>,
) -> Result<Vec<EpisodeMetrics>, EnvError> {
    let (want, have) = (net_for(&world.scenario), agent.net());
    if want != have {
        let shape = |n: &NetConfig| {
            let [c, h, w] = n.image.unwrap_or([0; 3]);
            format!("{} state values, a {c}×{h}×{w} image", n.state_dim)
        };
        return Err(EnvError::Interface(format!(
            "the scenario's observation ({}) differs from the one the run was trained on ({}): \
             give the scenario its `[observation]` settings (the run's config.json has them)",
            shape(&want),
            shape(&have)
        )));
    }
    let mut out = Vec::new();
    let mut env = NavEnv::new(world)?;
    env.set_discount(discount);
    let space = Env::action_space(&env);
    let mut act = [0f32; 2];
    for &seed in seeds {
        env.reset(seed, episode)?;
        loop {
            let o = Env::observation(&env);
            let u = agent.greedy(o.state, o.image);
            space.from_unit(&u, &mut act);
            let t = Env::step(&mut env, &act)?;
            if t.done() {
                break;
            }
        }
        out.push(env.metrics.clone());
    }
    Ok(out)
}
