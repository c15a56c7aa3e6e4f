//! `seaway train` and `seaway bench ppo`.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use seaway_agents::ppo::{update_rng, Ppo, PpoConfig};
use seaway_agents::train::{
    nav_config, new_run_config, train, AgentConfig, Algo, Overrides, Progress, RunState,
};
use seaway_core::progress::ProgressLine;
use seaway_sim::env::{NavEnv, World};
use seaway_sim::gym::Env;
use seaway_sim::scenario::Scenario;
use seaway_sim::vec_env::{Envs, Finished};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::Instant;

fn parse_algo(s: &str) -> std::result::Result<Algo, String> {
    Algo::parse(s).map_err(|e| e.to_string())
}

#[derive(Args)]
pub struct TrainArgs {
    /// ppo (the paper's CRL with the curriculum on), a2c (CL-A2C), ddpg, or abddqn
    /// (CL-ABDDQN: action-branching dueling double DQN). For ddpg and abddqn, --n-steps is the
    /// number of vectorised steps between checkpoints.
    #[arg(long, default_value = "ppo", value_parser = parse_algo)]
    pub algo: Algo,
    /// Train with ω fixed at ω_f (the paper's "CRL w/o CL").
    #[arg(long)]
    pub no_curriculum: bool,
    /// Train seaway's navigator (the plan's `pilot` method, with PPO): the action corrects the
    /// least-fuel plan (`action.mode = "plan"`), with potential-based progress, the time to the
    /// deadline in the state, a stronger safety term and the safety filter on its command
    /// (`action.shield_margin = 1.25`; docs/notes/agents.md).
    #[arg(long)]
    pub pilot: bool,
    #[arg(long, default_value = "case1")]
    pub scenario: String,
    /// Finished episodes to train for (default 1000; the last update may finish a few more,
    /// which are recorded too). With --resume, raises the run's budget.
    #[arg(long)]
    pub episodes: Option<u64>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Environment copies stepped together.
    #[arg(long)]
    pub envs: Option<usize>,
    /// Steps per copy between updates.
    #[arg(long)]
    pub n_steps: Option<usize>,
    #[arg(long)]
    pub batch_size: Option<usize>,
    #[arg(long)]
    pub epochs: Option<usize>,
    #[arg(long)]
    pub learning_rate: Option<f64>,
    /// Discount factor per environment step (10 min by default; default 0.99). The reward pays
    /// progress each step, so a smaller γ favours arriving early over saving fuel.
    #[arg(long)]
    pub gamma: Option<f64>,
    /// The run folder (config.json, episodes.csv, checkpoints).
    #[arg(long, required_unless_present = "resume")]
    pub out: Option<PathBuf>,
    /// Continue the run in this folder from its latest checkpoint.
    /// (The agent's settings are the run's own: the flags above that set them are refused.)
    #[arg(long, conflicts_with_all = [
        "out", "scenario", "no_curriculum", "pilot", "fuel_model", "envs", "n_steps", "batch_size",
        "epochs", "learning_rate", "gamma",
    ])]
    pub resume: Option<PathBuf>,
    /// A trained fuel model (`seaway fuel train`) for the environment to call every step,
    /// copied into the run folder; default the physics formula.
    #[arg(long)]
    pub fuel_model: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

/// A training run's progress: episodes done, the recent reward and arrival rate, steps/s.
struct Bar {
    total: u64,
    recent: VecDeque<(f64, bool)>,
    start: Instant,
    /// Env steps at the first update of this process (a resumed run starts above zero).
    steps0: Option<u64>,
    line: ProgressLine,
}

impl Progress for Bar {
    fn episode(&mut self, _k: u64, f: &Finished) {
        let arrived = f.metrics.as_ref().is_some_and(|m| m.arrived);
        self.recent.push_back((f.episode_return, arrived));
        if self.recent.len() > 20 {
            self.recent.pop_front();
        }
    }
    fn update(&mut self, s: &RunState) {
        let n = self.recent.len().max(1) as f64;
        let r = self.recent.iter().map(|x| x.0).sum::<f64>() / n;
        let a = self.recent.iter().filter(|x| x.1).count() as f64 / n;
        let steps0 = *self.steps0.get_or_insert(s.env_steps);
        let sps = (s.env_steps - steps0) as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
        let done = s.episodes_finished.min(self.total);
        self.line.show(
            done as f64 / self.total.max(1) as f64,
            &format!(
                "episode {done}/{}  reward {r:.1}  arrival {:.0} %  {sps:.0} steps/s",
                self.total,
                a * 100.0
            ),
        );
    }
}

impl TrainArgs {
    /// The flags that change the algorithm's navigation defaults.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            envs: self.envs,
            n_steps: self.n_steps,
            batch_size: self.batch_size,
            epochs: self.epochs,
            learning_rate: self.learning_rate,
            gamma: self.gamma,
        }
    }
}

/// The algorithm's navigation defaults with the command line's overrides.
fn agent_config(a: &TrainArgs) -> Result<AgentConfig> {
    Ok(nav_config(a.algo, &a.overrides())?)
}

pub fn run_train(a: TrainArgs) -> Result<()> {
    if a.episodes == Some(0) {
        bail!("--episodes must be at least 1");
    }
    let (dir, resume) = match (&a.resume, &a.out) {
        (Some(d), _) => (d.clone(), true),
        (None, Some(d)) => (d.clone(), false),
        _ => bail!("give --out runs/NAME, or --resume runs/NAME"),
    };
    if !resume {
        let mut scenario = Scenario::load(&a.scenario)?;
        let mut agent = agent_config(&a)?;
        if a.pilot {
            if !seaway_agents::pilot::agent(&mut agent) {
                bail!("--pilot trains with PPO: leave --algo out (or give --algo ppo)");
            }
            // The pilot's own γ unless the command line gives one.
            if let (Some(g), AgentConfig::Ppo(c)) = (a.gamma, &mut agent) {
                c.gamma = g;
            }
            scenario = seaway_agents::pilot::scenario(scenario, agent.gamma());
        }
        let mut cfg = new_run_config(
            a.algo,
            scenario,
            !a.no_curriculum,
            a.episodes.unwrap_or(1000),
            a.seed,
            agent,
        )?;
        if dir.join("config.json").exists() {
            bail!(
                "{} already holds a run (continue it with --resume {0}, or pick another --out)",
                dir.display()
            );
        }
        seaway_core::io::create_folder(&dir)?;
        if let Some(m) = &a.fuel_model {
            cfg.fuel_model = Some(seaway_agents::train::attach_fuel_model(&dir, m)?);
        }
        seaway_core::io::write_atomic(dir.join("config.json"), &serde_json::to_vec_pretty(&cfg)?)
            .with_context(|| format!("writing {}", dir.join("config.json").display()))?;
    }
    if let (true, Some(n)) = (resume, a.episodes) {
        // A larger budget for a resumed run: rewrite the configuration's episode count.
        let p = dir.join("config.json");
        let t = std::fs::read_to_string(&p)
            .with_context(|| format!("{}: not a run folder", dir.display()))?;
        let mut v: serde_json::Value = serde_json::from_str(&t)?;
        let had = v["episodes"].as_u64().unwrap_or(0);
        if n < had {
            bail!("--episodes {n}: the run already has a budget of {had}");
        }
        v["episodes"] = n.into();
        seaway_core::io::write_atomic(&p, &serde_json::to_vec_pretty(&v)?)?;
    }
    let total: u64 = {
        let t = std::fs::read_to_string(dir.join("config.json"))
            .with_context(|| format!("{}: not a run folder", dir.display()))?;
        let v: serde_json::Value = serde_json::from_str(&t)?;
        v["episodes"].as_u64().unwrap_or(0)
    };
    let mut bar = Bar {
        total,
        recent: VecDeque::new(),
        start: Instant::now(),
        steps0: None,
        line: if a.json {
            ProgressLine::quiet()
        } else {
            ProgressLine::new()
        },
    };
    let t = Instant::now();
    let st = train(&dir, resume, &mut bar)?;
    bar.line
        .done(&format!("trained to {} episodes", st.episodes_finished));
    let r = serde_json::json!({
        "run": dir.display().to_string(),
        "episodes": st.episodes_finished,
        "updates": st.updates,
        "env_steps": st.env_steps,
        "wall_s": st.wall_s,
        "this_session_s": t.elapsed().as_secs_f64(),
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "trained {}: {} episodes, {} updates, {} env steps in {:.0} s (config, episodes.csv and checkpoint in {0})",
            dir.display(),
            r["episodes"],
            st.updates,
            st.env_steps,
            st.wall_s
        );
    }
    Ok(())
}

#[derive(Subcommand)]
pub enum BenchCommand {
    /// PPO training throughput on case1 with the paper's network: env steps/s including the
    /// updates, and the update alone (samples/s).
    Ppo(PpoBenchArgs),
    /// Traffic diffusion model: training steps/s on one batch, and the time to generate 1,000
    /// tracks with the fast sampler.
    Dm(DmBenchArgs),
}

#[derive(Args)]
pub struct DmBenchArgs {
    /// Points per trajectory.
    #[arg(long, default_value_t = 64)]
    pub len: usize,
    #[arg(long, default_value_t = 128)]
    pub batch_size: usize,
    /// Training steps to time.
    #[arg(long, default_value_t = 30)]
    pub steps: usize,
    /// Tracks to generate with DDIM.
    #[arg(long, default_value_t = 1000)]
    pub n: usize,
    /// DDIM steps.
    #[arg(long, default_value_t = 50)]
    pub ddim_steps: usize,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct PpoBenchArgs {
    #[arg(long, default_value_t = 2048)]
    pub n_steps: usize,
    #[arg(long, default_value_t = 256)]
    pub batch_size: usize,
    #[arg(long, default_value_t = 10)]
    pub epochs: usize,
    /// Environment copies (SB3's default is one).
    #[arg(long, default_value_t = 1)]
    pub envs: usize,
    /// Rollout-and-update cycles to time.
    #[arg(long, default_value_t = 1)]
    pub rollouts: usize,
    #[arg(long, default_value = "case1")]
    pub scenario: String,
    #[arg(long)]
    pub json: bool,
}

pub fn run_bench(c: BenchCommand) -> Result<()> {
    match c {
        BenchCommand::Ppo(a) => bench_ppo(a),
        BenchCommand::Dm(a) => bench_dm(a),
    }
}

fn bench_dm(a: DmBenchArgs) -> Result<()> {
    use seaway_traffic_model::diffusion::{Ddpm, DmConfig, Norm};
    if a.len < 2 || a.batch_size == 0 || a.steps == 0 || a.n == 0 || a.ddim_steps == 0 {
        bail!("--len must be at least 2, --batch-size, --steps, --n and --ddim-steps at least 1");
    }
    let cfg = DmConfig {
        len: a.len,
        batch_size: a.batch_size,
        // The denoiser bench/dm_torch.sh runs in PyTorch (dilated, as the default): no place
        // conditioning.
        condition_on_place: false,
        ..DmConfig::default()
    };
    let norm = Norm {
        lat_min: 0.0,
        lat_max: 1.0,
        lon_min: 0.0,
        lon_max: 1.0,
        sog_max_kn: 30.0,
        local_half_deg: None,
        step_scale_nm: None,
    };
    let mut dm = Ddpm::new(cfg.clone(), norm, 0);
    // One fixed batch of smooth trajectories, as the PyTorch side uses.
    let data: Vec<f32> = (0..a.batch_size * a.len * 3)
        .map(|i| ((i as f32) * 0.013).sin() * 0.8)
        .collect();
    let mut rng = seaway_agents::ppo::update_rng(0, 0);
    dm.train_step(&data, &mut rng);
    let t = Instant::now();
    for _ in 0..a.steps {
        dm.train_step(&data, &mut rng);
    }
    let train_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let x = dm.sample(a.n, &[], Some(a.ddim_steps), 1);
    let sample_s = t.elapsed().as_secs_f64();
    let r = serde_json::json!({
        "train_steps_per_s": a.steps as f64 / train_s,
        "batch_size": a.batch_size,
        "len": a.len,
        "channels": cfg.channels,
        "blocks": cfg.blocks,
        "sample_n": a.n,
        "sample_ddim_steps": a.ddim_steps,
        "sample_s": sample_s,
        "sampled_values": x.len(),
        "threads": rayon::current_num_threads(),
        "backend": if cfg!(feature = "cuda") { "burn cuda" } else { "burn flex (CPU)" },
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "DDPM denoiser (T = {}, batch {}, {} channels × {} blocks): {:.1} training steps/s; {} tracks by DDIM-{} in {:.2} s",
            a.len, a.batch_size, cfg.channels, cfg.blocks,
            r["train_steps_per_s"].as_f64().unwrap_or(0.0), a.n, a.ddim_steps, sample_s
        );
    }
    Ok(())
}

fn bench_ppo(a: PpoBenchArgs) -> Result<()> {
    if a.n_steps == 0 || a.batch_size == 0 || a.epochs == 0 || a.envs == 0 || a.rollouts == 0 {
        bail!("--n-steps, --batch-size, --epochs, --envs and --rollouts must be at least 1");
    }
    let world = World::new(Scenario::load(&a.scenario)?)?;
    // The traffic realisations are built before the clock starts, as a training run builds
    // them once and SB3's stand-in environment has none to build: the figures are training's.
    let t_setup = Instant::now();
    world.prewarm(0..world.scenario.traffic.seed_pool)?;
    let setup_s = t_setup.elapsed().as_secs_f64();
    let cfg = PpoConfig {
        n_envs: a.envs,
        n_steps: a.n_steps,
        batch_size: a.batch_size,
        epochs: a.epochs,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(cfg, seaway_agents::train::net_for(&world.scenario), 2, 0);
    let w = world.clone();
    let mut envs = Envs::new(
        a.envs,
        || Ok(Box::new(NavEnv::new(w.clone())?) as Box<dyn Env>),
        0,
        0,
        0,
    )?;
    let (mut collect_s, mut update_s, mut samples, mut steps) = (0.0, 0.0, 0usize, 0usize);
    let t_all = Instant::now();
    for k in 0..a.rollouts {
        let mut rng = update_rng(0, k as u64);
        let t = Instant::now();
        let r = ppo.collect(&mut envs, &mut rng, |_| {})?;
        collect_s += t.elapsed().as_secs_f64();
        steps += r.log_probs.len();
        let t = Instant::now();
        let u = ppo.update(&r, &mut rng);
        update_s += t.elapsed().as_secs_f64();
        samples += u.samples;
        ppo.recycle(r);
    }
    let total_s = t_all.elapsed().as_secs_f64();
    let r = serde_json::json!({
        "env_steps_per_s": steps as f64 / total_s,
        "update_samples_per_s": samples as f64 / update_s,
        "collect_steps_per_s": steps as f64 / collect_s,
        "n_steps": a.n_steps,
        "batch_size": a.batch_size,
        "epochs": a.epochs,
        "envs": a.envs,
        "rollouts": a.rollouts,
        "env_steps": steps,
        "update_samples": samples,
        "collect_s": collect_s,
        "update_s": update_s,
        "total_s": total_s,
        "setup_s": setup_s,
        "threads": rayon::current_num_threads(),
        "backend": if cfg!(feature = "cuda") { "burn cuda" } else { "burn flex (CPU)" },
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "PPO on {} ({} env × {} steps, batch {}, {} epochs, {}): {:.1} env steps/s end to end; update {:.0} samples/s; rollout {:.0} steps/s",
            world.scenario.name,
            a.envs,
            a.n_steps,
            a.batch_size,
            a.epochs,
            r["backend"].as_str().unwrap_or(""),
            r["env_steps_per_s"].as_f64().unwrap_or(0.0),
            r["update_samples_per_s"].as_f64().unwrap_or(0.0),
            r["collect_steps_per_s"].as_f64().unwrap_or(0.0),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        a: TrainArgs,
    }

    fn args(v: &[&str]) -> Result<TrainArgs, clap::Error> {
        Cli::try_parse_from(std::iter::once("train").chain(v.iter().copied())).map(|c| c.a)
    }

    #[test]
    fn gamma_reaches_every_algorithm_and_is_checked() {
        let gamma = |algo: &str, g: &str| {
            let a = args(&["--algo", algo, "--gamma", g, "--out", "r"]).unwrap();
            agent_config(&a).unwrap().gamma()
        };
        for algo in ["ppo", "a2c", "ddpg", "abddqn"] {
            assert_eq!(gamma(algo, "0.999"), 0.999, "{algo}");
        }
        let a = args(&["--algo", "ppo", "--out", "r"]).unwrap();
        let AgentConfig::Ppo(c) = agent_config(&a).unwrap() else {
            panic!("ppo")
        };
        assert_eq!(c.gamma, 0.99, "the default");
        for bad in ["0", "1.5", "NaN"] {
            let a = args(&["--gamma", bad, "--out", "r"]).unwrap();
            let e = agent_config(&a).unwrap_err().to_string();
            assert!(e.contains("--gamma"), "{bad}: {e}");
            let a = args(&["--learning-rate", bad, "--out", "r"]).unwrap();
            let e = agent_config(&a)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            let refused = e.contains("--learning-rate must be positive and finite");
            assert_eq!(refused, bad != "1.5", "{bad}: {e}");
        }
        // A resumed run keeps its own settings.
        assert!(args(&["--resume", "r", "--gamma", "0.9"]).is_err());
        assert!(args(&["--resume", "r", "--learning-rate", "1e-3"]).is_err());
        assert!(args(&["--resume", "r", "--episodes", "2000"]).is_ok());
    }

    #[test]
    fn a_budget_of_no_episodes_is_refused_before_a_folder_is_made() {
        let dir = std::env::temp_dir().join(format!("seaway-train-0-{}", std::process::id()));
        let a = args(&["--episodes", "0", "--out", dir.to_str().unwrap()]).unwrap();
        let e = run_train(a).unwrap_err().to_string();
        assert!(e.contains("--episodes must be at least 1"), "{e}");
        assert!(!dir.exists());
    }
}
