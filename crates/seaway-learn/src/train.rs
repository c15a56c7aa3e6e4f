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
//! A checkpoint is taken after every `checkpoint_every` updates. Resuming loads the latest one,
//! cuts `episodes.csv` back to the episodes that checkpoint had counted (rows of a killed
//! rollout would otherwise be counted twice) and starts fresh episodes from the saved episode
//! counters, so no episode is counted twice or lost.

use crate::envs::{Envs, Finished};
use crate::nets::NetConfig;
use crate::ppo::{optimiser, update_rng, Ppo, PpoConfig, UpdateStats};
use burn::module::Module;
use seaway_core::io::write_atomic;
use seaway_sim::env::{EnvError, EpisodeMetrics, NavEnv, World};
use seaway_sim::gym::Env;
use seaway_sim::scenario::Scenario;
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
    pub algo: String,
    /// The paper's curriculum ω(e); off gives "CRL w/o CL" (ω fixed at ω_f).
    pub curriculum: bool,
    /// Stop after this many finished episodes.
    pub episodes: u64,
    pub seed: u64,
    pub checkpoint_every: u64,
    pub ppo: PpoConfig,
    pub net: NetConfig,
    /// The scenario as resolved (a built-in case or a file), in full.
    pub scenario: Scenario,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    pub updates: u64,
    /// Reward-normalisation statistics of the agent at the checkpoint.
    #[serde(default)]
    pub return_stat: crate::ppo::RunningStat,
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
        ent_coef: 0.0,
        log_std_init: -0.5,
        normalize_reward: true,
        ..PpoConfig::default()
    }
}

/// The default settings of `algo` on the navigation task.
pub fn default_nav_config(algo: &str) -> PpoConfig {
    match algo {
        "a2c" => PpoConfig {
            log_std_init: -0.5,
            normalize_reward: true,
            ..PpoConfig::a2c(8)
        },
        _ => default_nav_ppo(),
    }
}

/// The scenario as a run trains it: without the curriculum, ω stays at ω_f.
pub fn run_world(cfg: &RunConfig) -> Result<Arc<World>, EnvError> {
    let mut s = cfg.scenario.clone();
    if !cfg.curriculum {
        s.curriculum = s.curriculum.fixed();
    }
    World::new(s)
}

fn net_for(world: &World) -> NetConfig {
    let p = world.scenario.observation.pixels;
    NetConfig::new(9, Some([3, p, p]))
}

/// A fresh run configuration for `scenario`.
pub fn new_run_config(
    algo: &str,
    scenario: Scenario,
    curriculum: bool,
    episodes: u64,
    seed: u64,
    ppo: PpoConfig,
) -> Result<RunConfig, TrainError> {
    if algo != "ppo" && algo != "a2c" {
        return Err(TrainError::Config(format!(
            "--algo {algo}: ppo and a2c train in this version (ddpg and abddqn are not built yet)"
        )));
    }
    let p = scenario.observation.pixels;
    Ok(RunConfig {
        algo: algo.into(),
        curriculum,
        episodes,
        seed,
        checkpoint_every: 1,
        ppo,
        net: NetConfig::new(9, Some([3, p, p])),
        scenario,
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
    fn update(&mut self, _state: &RunState, _stats: &UpdateStats) {}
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
    let world = run_world(&cfg)?;
    let mut ppo = Ppo::new(cfg.ppo.clone(), cfg.net, 2, cfg.seed);
    let mut state = RunState::default();
    let csv_path = dir.join("episodes.csv");
    if resume {
        if let Some(ck) = latest_checkpoint(dir)? {
            state = load_checkpoint(&ck, &mut ppo)?;
            ppo.return_stat = state.return_stat;
        }
        truncate_csv(&csv_path, state.episodes_finished.min(cfg.episodes))?;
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
        cfg.ppo.n_envs,
        || Ok(Box::new(NavEnv::new(w.clone())?) as Box<dyn Env>),
        cfg.seed.wrapping_mul(1_000_003),
        state.episodes_finished,
        state.episodes_started,
    )?;
    let t0 = std::time::Instant::now();
    let wall0 = state.wall_s;
    while state.episodes_finished < cfg.episodes {
        let mut rng = update_rng(cfg.seed, state.updates);
        let mut rows = Vec::new();
        let mut finished_now = state.episodes_finished;
        let r = ppo.collect(&mut envs, &mut rng, |f| {
            if finished_now < cfg.episodes {
                rows.push((finished_now, f.clone()));
            }
            finished_now += 1;
        })?;
        let steps_now = state.env_steps + r.log_probs.len() as u64;
        let wall = wall0 + t0.elapsed().as_secs_f64();
        for (k, f) in &rows {
            // The world's curriculum is already fixed at ω_f when the run has none.
            let omega = world.scenario.curriculum.omega_nm(f.episode_index);
            writeln!(csv, "{}", csv_row(*k, f, omega, steps_now, wall))
                .map_err(|e| file_err(&csv_path, e))?;
            progress.episode(*k, f);
        }
        csv.flush().map_err(|e| file_err(&csv_path, e))?;
        let stats = ppo.update(&r, &mut rng);
        state.updates += 1;
        state.env_steps = steps_now;
        state.episodes_finished = envs.episodes_finished;
        state.episodes_started = envs.episodes_started;
        state.wall_s = wall0 + t0.elapsed().as_secs_f64();
        state.return_stat = ppo.return_stat;
        progress.update(&state, &stats);
        if state.updates % cfg.checkpoint_every.max(1) == 0
            || state.episodes_finished >= cfg.episodes
        {
            save_checkpoint(dir, &ppo, &state)?;
        }
    }
    Ok(state)
}

fn latest_checkpoint(dir: &Path) -> Result<Option<PathBuf>, TrainError> {
    let p = dir.join("checkpoint");
    match std::fs::read_to_string(&p) {
        Ok(name) => Ok(Some(dir.join(name.trim()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(file_err(&p, e)),
    }
}

/// Writes `ckpt-NNNNNN/` in full, then points `checkpoint` at it, then removes older ones.
pub fn save_checkpoint(dir: &Path, ppo: &Ppo, state: &RunState) -> Result<(), TrainError> {
    let name = format!("ckpt-{:06}", state.updates);
    let tmp = dir.join(format!(".{name}.tmp"));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| file_err(&tmp, e))?;
    ppo.model
        .clone()
        .save_file(tmp.join("model.bpk"))
        .map_err(|e| file_err(&tmp.join("model.bpk"), format!("{e:?}")))?;
    ppo.optim
        .save(tmp.join("optim.bpk"))
        .map_err(|e| file_err(&tmp.join("optim.bpk"), format!("{e:?}")))?;
    let st = serde_json::to_vec_pretty(state).expect("state serialises");
    write_atomic(&tmp.join("state.json"), &st).map_err(|e| file_err(&tmp, e))?;
    let fin = dir.join(&name);
    let _ = std::fs::remove_dir_all(&fin);
    std::fs::rename(&tmp, &fin).map_err(|e| file_err(&fin, e))?;
    let ptr = dir.join("checkpoint");
    write_atomic(&ptr, name.as_bytes()).map_err(|e| file_err(&ptr, e))?;
    // Older checkpoints are no longer needed.
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if n.starts_with("ckpt-") && n != name {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
    Ok(())
}

fn load_checkpoint(ck: &Path, ppo: &mut Ppo) -> Result<RunState, TrainError> {
    let sp = ck.join("state.json");
    let st: RunState =
        serde_json::from_str(&std::fs::read_to_string(&sp).map_err(|e| file_err(&sp, e))?)
            .map_err(|e| file_err(&sp, e))?;
    let mp = ck.join("model.bpk");
    let model = ppo
        .model
        .clone()
        .try_load_file(&mp)
        .map_err(|e| file_err(&mp, format!("{e:?}")))?;
    ppo.model = model;
    let op = ck.join("optim.bpk");
    ppo.optim = optimiser(&ppo.cfg)
        .load(&op)
        .map_err(|e| file_err(&op, format!("{e:?}")))?;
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
    pub ppo: Ppo,
    pub state: RunState,
}

/// Loads a run's latest checkpoint.
pub fn load_run(dir: &Path) -> Result<TrainedRun, TrainError> {
    let cfg_path = dir.join("config.json");
    let config: RunConfig = serde_json::from_str(
        &std::fs::read_to_string(&cfg_path).map_err(|e| file_err(&cfg_path, e))?,
    )
    .map_err(|e| file_err(&cfg_path, e))?;
    let mut ppo = Ppo::new(config.ppo.clone(), config.net, 2, config.seed);
    let ck = latest_checkpoint(dir)?.ok_or_else(|| TrainError::File {
        path: dir.to_path_buf(),
        msg: "no checkpoint yet (train first, or wait for the first update)".into(),
    })?;
    let state = load_checkpoint(&ck, &mut ppo)?;
    Ok(TrainedRun { config, ppo, state })
}

/// The greedy policy of a run on `world`, one episode per seed, at curriculum index `episode`.
pub fn evaluate(
    ppo: &Ppo,
    world: Arc<World>,
    seeds: &[u64],
    episode: u64,
) -> Result<Vec<EpisodeMetrics>, EnvError> {
    if net_for(&world) != ppo.net {
        return Err(EnvError::Traffic(
            "the scenario's observation differs from the one the run was trained on".into(),
        ));
    }
    let mut out = Vec::new();
    let mut env = NavEnv::new(world)?;
    let space = Env::action_space(&env);
    let mut act = [0f32; 2];
    for &seed in seeds {
        env.reset(seed, episode)?;
        loop {
            let o = Env::observation(&env);
            let u = ppo.greedy(o.state, o.image);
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
