//! `seaway env …` and `seaway eval`.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use seaway_core::geo::LatLon;
use seaway_core::time::{format_utc, parse_utc_ms};
use seaway_sim::currents::{CurrentField, MonthlyGrid};
use seaway_sim::env::{EpisodeMetrics, NavEnv, World};
use seaway_sim::policy::{run_episode, Planner, Policy, Reference};
use seaway_sim::scenario::{CurrentSource, Scenario};
use seaway_sim::vec_env::Envs;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

#[derive(Subcommand)]
pub enum EnvCommand {
    /// The current (u_ms, v_ms, speed_kn, dir_to_deg) at each lat,lon,time row of a CSV.
    Currents(CurrentsArgs),
    /// Benchmark: full environment steps per second with the vectorised environment.
    Bench(BenchArgs),
    /// Draw the three observation channels and a map of the scene at one step (PNG).
    Render(RenderArgs),
    /// Play a list of actions from a reset and print every step as a JSON line: what the
    /// Python package's environment is checked against.
    Replay(ReplayArgs),
}

#[derive(Args)]
pub struct ReplayArgs {
    #[arg(long, default_value = "case1")]
    pub scenario: String,
    /// Traffic seed of the episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Curriculum episode index for ω(e).
    #[arg(long, default_value_t = 0)]
    pub episode: u64,
    /// A CSV of actions, one `dpsi_deg,stw_kn` per line (a header line is allowed); the replay
    /// stops at the episode's end or the file's.
    #[arg(long)]
    pub actions: PathBuf,
    #[arg(long)]
    pub fuel_model: Option<PathBuf>,
}

#[derive(Args)]
pub struct RenderArgs {
    #[arg(long, default_value = "case1")]
    pub scenario: String,
    /// Traffic seed of the episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Steps to sail before drawing (the episode's end, if it comes first).
    #[arg(long, default_value_t = 0)]
    pub step: usize,
    /// Who sails those steps: planner (the sea route), straight or optimal (the least-fuel plan).
    #[arg(long, default_value = "planner")]
    pub policy: String,
    /// Curriculum episode index for ω(e) (default 0, the widest arrival circle).
    #[arg(long, default_value_t = 0)]
    pub episode: u64,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct CurrentsArgs {
    /// A scenario (case1, case2, case3 or a TOML file) whose current field to use.
    #[arg(long, conflicts_with = "grid")]
    pub scenario: Option<String>,
    /// A monthly climatology CSV (`month,lat,lon,u,v`, m/s).
    #[arg(long)]
    pub grid: Option<PathBuf>,
    /// CSV with columns lat, lon, time (ISO 8601 UTC).
    #[arg(long)]
    pub points: PathBuf,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct BenchArgs {
    #[arg(long, default_value = "case1")]
    pub scenario: String,
    /// Environment copies stepped in parallel.
    #[arg(long, default_value_t = 64)]
    pub envs: usize,
    /// Steps of each copy.
    #[arg(long, default_value_t = 200)]
    pub steps: usize,
    /// A trained fuel model (from `seaway fuel train`) to call at every step instead of the
    /// physics formula.
    #[arg(long)]
    pub fuel_model: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

/// The scenario's world, with a trained fuel model when one is given.
pub fn load_world(scenario: &str, fuel_model: Option<&std::path::Path>) -> Result<Arc<World>> {
    Ok(World::load(scenario, fuel_model)?)
}

/// Peak resident memory of this process, MiB (Linux; `None` elsewhere).
fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

#[derive(Args)]
pub struct EvalArgs {
    /// A reference policy: straight, planner or optimal (the least-fuel plan of `seaway route
    /// plan`, followed without traffic avoidance).
    #[arg(long, required_unless_present = "run", conflicts_with = "run")]
    pub policy: Option<String>,
    /// A trained run folder (from `seaway train`): its greedy policy, acting and observing as it
    /// trained (the run's `[action]` and `[observation]` replace the scenario's).
    #[arg(long)]
    pub run: Option<PathBuf>,
    #[arg(long, default_value = "case1")]
    pub scenario: String,
    /// Episodes, with traffic seeds from --first-seed on.
    #[arg(long, default_value_t = 5)]
    pub seeds: u64,
    /// The first traffic seed. Evaluation plays one traffic realisation per seed; the default,
    /// 1,000,000, starts past anything training meets (it plays seeds modulo the scenario's
    /// `seed_pool`, 16), so a trained policy is judged on traffic it never saw. `0` replays
    /// training's first realisations.
    #[arg(long, default_value_t = seaway_sim::scenario::HELD_OUT_SEED0)]
    pub first_seed: u64,
    /// Curriculum episode index for the arrival threshold ω(e) (default: past the curriculum, ω_f).
    #[arg(long)]
    pub episode: Option<u64>,
    /// A trained fuel model (from `seaway fuel train`) instead of the physics formula.
    #[arg(long)]
    pub fuel_model: Option<PathBuf>,
    /// Also report each episode's discounted return `Σ γ^t r_t` (`discounted_ar`), the
    /// objective the agents maximise (they train with γ = 0.99 unless `train --gamma` said
    /// otherwise), beside AR, its undiscounted sum.
    #[arg(long)]
    pub gamma: Option<f64>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(c: EnvCommand) -> Result<()> {
    match c {
        EnvCommand::Currents(a) => currents(a),
        EnvCommand::Bench(a) => bench(a),
        EnvCommand::Render(a) => render(a),
        EnvCommand::Replay(a) => replay(a),
    }
}

/// The actions of a replay file, each `dpsi_deg,stw_kn`.
fn read_actions(path: &std::path::Path) -> Result<Vec<[f32; 2]>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || (i == 0 && line.starts_with(|c: char| c.is_ascii_alphabetic())) {
            continue;
        }
        let v: Vec<f32> = line
            .split(',')
            .map(|x| x.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .with_context(|| {
                format!("{} line {}: `{line}` is not numbers", path.display(), i + 1)
            })?;
        let [a, b] = v[..] else {
            bail!(
                "{} line {}: {} values, an action is dpsi_deg,stw_kn",
                path.display(),
                i + 1,
                v.len()
            );
        };
        out.push([a, b]);
    }
    Ok(out)
}

/// One step of a replay, as printed.
#[derive(Serialize)]
struct ReplayStep<'a> {
    step: usize,
    state: &'a [f32],
    /// CRC-32 of the image's little-endian f32 bytes.
    image_crc32: u32,
    reward: f64,
    terminated: bool,
    truncated: bool,
}

fn replay(a: ReplayArgs) -> Result<()> {
    use seaway_sim::gym::{Env, ResetOptions};
    let world = load_world(&a.scenario, a.fuel_model.as_deref())?;
    let actions = read_actions(&a.actions)?;
    let mut env = NavEnv::new(world)?;
    Env::reset(&mut env, a.seed, ResetOptions { episode: a.episode })?;
    let crc = |img: &[f32]| {
        let mut h = crc32fast::Hasher::new();
        for v in img {
            h.update(&v.to_le_bytes());
        }
        h.finalize()
    };
    use std::io::Write;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    fn line(out: &mut impl Write, s: &ReplayStep) -> Result<()> {
        serde_json::to_writer(&mut *out, s)?;
        writeln!(out)?;
        Ok(())
    }
    let obs = Env::observation(&env);
    line(
        &mut out,
        &ReplayStep {
            step: 0,
            state: obs.state,
            image_crc32: crc(obs.image),
            reward: 0.0,
            terminated: false,
            truncated: false,
        },
    )?;
    for (k, act) in actions.iter().enumerate() {
        let t = Env::step(&mut env, act)?;
        let obs = Env::observation(&env);
        line(
            &mut out,
            &ReplayStep {
                step: k + 1,
                state: obs.state,
                image_crc32: crc(obs.image),
                reward: t.reward,
                terminated: t.terminated,
                truncated: t.truncated,
            },
        )?;
        if t.terminated || t.truncated {
            break;
        }
    }
    writeln!(out, "{}", serde_json::json!({ "metrics": env.metrics }))?;
    out.flush()?;
    Ok(())
}

#[derive(Serialize)]
struct CurrentRow {
    lat: f64,
    lon: f64,
    time: String,
    u_ms: f64,
    v_ms: f64,
    speed_kn: f64,
    dir_to_deg: f64,
}

fn currents(a: CurrentsArgs) -> Result<()> {
    let field: Box<dyn CurrentField> = match (&a.grid, &a.scenario) {
        (Some(g), _) => Box::new(MonthlyGrid::from_csv(g)?),
        (None, Some(s)) => {
            let scn = Scenario::load(s)?;
            match scn.currents.source {
                CurrentSource::Embedded => Box::new(MonthlyGrid::embedded().clone()),
                CurrentSource::Csv => Box::new(MonthlyGrid::from_csv(std::path::Path::new(
                    scn.currents.path.as_deref().unwrap_or(""),
                ))?),
                CurrentSource::None => Box::new(seaway_sim::currents::NoCurrent),
            }
        }
        (None, None) => bail!("give --scenario caseK or --grid FILE.csv"),
    };
    let p = a.points.display().to_string();
    let mut rdr = csv::Reader::from_path(&a.points).with_context(|| format!("cannot read {p}"))?;
    let header: Vec<String> = rdr
        .headers()?
        .iter()
        .map(|h| h.trim().to_ascii_lowercase())
        .collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|h| h == n)
            .with_context(|| format!("{p}: line 1: missing column `{n}` (need lat, lon, time)"))
    };
    let (cla, clo, ct) = (col("lat")?, col("lon")?, col("time")?);
    let mut rows = Vec::new();
    for (k, r) in rdr.records().enumerate() {
        let line = k + 2;
        let r = r.with_context(|| format!("{p}: line {line}"))?;
        let num = |c: usize, n: &str| -> Result<f64> {
            r.get(c)
                .and_then(|s| s.trim().parse::<f64>().ok())
                .with_context(|| {
                    format!(
                        "{p}: line {line}, column `{n}`: `{}` is not a number",
                        r.get(c).unwrap_or("")
                    )
                })
        };
        let (lat, lon) = (num(cla, "lat")?, num(clo, "lon")?);
        // Off the globe (or not finite) the fields answer "no current", which would pass for
        // a real answer.
        if !(-90.0..=90.0).contains(&lat) {
            bail!("{p}: line {line}, column `lat`: latitude {lat} is outside [-90, 90]");
        }
        if !(-180.0..=180.0).contains(&lon) {
            bail!("{p}: line {line}, column `lon`: longitude {lon} is outside [-180, 180]");
        }
        let ts = r.get(ct).unwrap_or("");
        let t = parse_utc_ms(ts).with_context(|| {
            format!("{p}: line {line}, column `time`: `{ts}` is not an ISO 8601 UTC time")
        })?;
        let c = field.current(LatLon::new(lat, lon), t);
        rows.push(CurrentRow {
            lat,
            lon,
            time: format_utc(t),
            u_ms: c.u_ms,
            v_ms: c.v_ms,
            speed_kn: c.speed_kn(),
            dir_to_deg: c.dir_to_deg(),
        });
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!("lat,lon,time,u_ms,v_ms,speed_kn,dir_to_deg");
        for r in &rows {
            println!(
                "{},{},{},{:.4},{:.4},{:.3},{:.1}",
                r.lat, r.lon, r.time, r.u_ms, r.v_ms, r.speed_kn, r.dir_to_deg
            );
        }
    }
    Ok(())
}

fn policy_named(name: &str, world: &World) -> Result<Box<dyn Policy>> {
    match Reference::parse(name) {
        Some(r) => r
            .policy(world)
            .with_context(|| format!("planning the `{name}` policy on {}", world.scenario.name)),
        None => bail!(
            "--policy: `{name}` is not straight, planner or optimal (trained runs come with the agents)"
        ),
    }
}

/// The environment after `policy` has sailed `steps` steps of an episode (fewer if the episode
/// ends first), with how it ended.
fn sail(
    world: Arc<World>,
    seed: u64,
    episode: u64,
    policy: &mut dyn Policy,
    steps: usize,
) -> Result<(NavEnv, seaway_sim::env::Outcome)> {
    let mut env = NavEnv::new(world)?;
    env.reset(seed, episode)?;
    policy.start(&env);
    while env.k < steps {
        let st = env.step(policy.act(&env));
        if st.terminated || st.truncated {
            return Ok((env, st.outcome));
        }
    }
    Ok((env, seaway_sim::env::Outcome::Running))
}

/// Sails `step` steps of `scenario` with the route planner and draws the scene.
pub fn render_png(scenario: &str, seed: u64, step: usize, out: &std::path::Path) -> Result<()> {
    let world = load_world(scenario, None)?;
    let (env, _) = sail(world, seed, 0, &mut Planner::default(), step)?;
    seaway_sim::render::scene(&env)
        .save_png(out)
        .with_context(|| format!("writing {}", out.display()))
}

fn render(a: RenderArgs) -> Result<()> {
    let world = load_world(&a.scenario, None)?;
    let mut policy = policy_named(&a.policy, &world)?;
    let (env, outcome) = sail(world.clone(), a.seed, a.episode, policy.as_mut(), a.step)?;
    let pic = seaway_sim::render::scene(&env);
    pic.save_png(&a.out)
        .with_context(|| format!("writing {}", a.out.display()))?;
    let r = serde_json::json!({
        "out": a.out.display().to_string(),
        "scenario": world.scenario.name,
        "seed": a.seed,
        "step": env.k,
        "outcome": outcome,
        "lat": env.state.pos.lat_deg,
        "lon": env.state.pos.lon_deg,
        "width": pic.width,
        "height": pic.height,
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "wrote {} ({}×{}): {} seed {} at step {} ({:.3}°N {:.3}°E){}",
            a.out.display(),
            pic.width,
            pic.height,
            world.scenario.name,
            a.seed,
            env.k,
            env.state.pos.lat_deg,
            env.state.pos.lon_deg,
            if outcome == seaway_sim::env::Outcome::Running {
                String::new()
            } else {
                format!(", episode ended: {outcome:?}")
            }
        );
    }
    Ok(())
}

fn bench(a: BenchArgs) -> Result<()> {
    if a.envs == 0 || a.steps == 0 {
        bail!("--envs and --steps must be at least 1");
    }
    let world = load_world(&a.scenario, a.fuel_model.as_deref())?;
    let t = Instant::now();
    world.prewarm(0..a.envs as u64)?;
    let mut v: Envs<NavEnv> = Envs::new(a.envs, || NavEnv::new(world.clone()), 0, 0, 0)?;
    let setup_s = t.elapsed().as_secs_f64();
    // Every copy steers straight for the destination with a little weave, so episodes run
    // their course (arrivals and groundings reset copies as training would).
    let dest = world.scenario.to();
    let mut actions = vec![0f32; 2 * a.envs];
    let t = Instant::now();
    let finished = drive(&mut v, dest, &mut actions, a.steps)?;
    let secs = t.elapsed().as_secs_f64();
    let steps = a.envs * a.steps;

    // The same run again with each part of the step timed (the timers cost a little, so the
    // figure above is taken without them).
    let p = step_profile(&mut v, dest, &mut actions, a.steps)?;
    let us = |ns: u64| ns as f64 / 1e3 / p.steps.max(1) as f64;
    let parts = serde_json::json!({
        "motion_and_currents": us(p.motion_ns),
        "fuel_model": us(p.fuel_ns),
        "safety_dcpa_tcpa": us(p.safety_ns),
        "land_check": us(p.land_ns),
        "reward_and_metrics": us(p.reward_ns),
        "observation": us(p.observation_ns),
    });

    let floor_steps_per_s = observation_floor(&mut v.images, a.envs);

    let per_copy = v.copies().iter().map(|e| e.own_bytes()).sum::<usize>() / a.envs;
    let shared = world.shared_bytes();
    let mib = |b: usize| b as f64 / (1024.0 * 1024.0);
    let r = serde_json::json!({
        "scenario": world.scenario.name,
        "envs": a.envs,
        "steps": steps,
        "seconds": secs,
        "steps_per_s": steps as f64 / secs,
        "episodes_finished": finished,
        "threads": rayon::current_num_threads(),
        "setup_s": setup_s,
        "traffic_vessels": world.scenario.traffic.vessels,
        "traffic_realisations": world.scenario.traffic.seed_pool,
        "fuel_model": a.fuel_model.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "physics".into()),
        "step_parts_us_one_thread": parts,
        "step_us_one_thread": us(p.motion_ns + p.fuel_ns + p.safety_ns + p.land_ns + p.reward_ns + p.observation_ns),
        "observation_floor_steps_per_s": floor_steps_per_s,
        "copy_mib": mib(per_copy),
        "shared_mib": mib(shared),
        "memory_64_copies_mib": mib(shared + 64 * per_copy),
        "peak_rss_mib": peak_rss_mib(),
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print_bench(&r, &parts, &a, setup_s);
    }
    Ok(())
}

/// `steps` vectorised steps, every copy steering straight for `dest` with a little weave so
/// that episodes run their course (arrivals and groundings reset copies as training would);
/// the episodes finished.
fn drive(
    v: &mut Envs<NavEnv>,
    dest: seaway_core::geo::LatLon,
    actions: &mut [f32],
    steps: usize,
) -> Result<usize> {
    let mut finished = 0usize;
    for k in 0..steps {
        for (act, e) in actions.chunks_mut(2).zip(v.copies()) {
            let want = e.state.pos.bearing_deg(dest);
            let dpsi = seaway_core::geo::angle_diff_deg(e.state.heading_deg, want)
                + if k % 7 == 0 { 10.0 } else { 0.0 };
            act.copy_from_slice(&[dpsi as f32, 12.0]);
        }
        v.step(actions)?;
        finished += v.finished.len();
    }
    Ok(finished)
}

/// Where a step's time goes on one thread: the copies' own timers over `steps` more steps.
fn step_profile(
    v: &mut Envs<NavEnv>,
    dest: seaway_core::geo::LatLon,
    actions: &mut [f32],
    steps: usize,
) -> Result<seaway_sim::env::StepProfile> {
    for e in v.copies_mut() {
        e.set_profiling(true);
    }
    drive(v, dest, actions, steps)?;
    let mut p = seaway_sim::env::StepProfile::default();
    for e in v.copies() {
        let q = e.profile().unwrap_or_default();
        p.steps += q.steps;
        p.motion_ns += q.motion_ns;
        p.fuel_ns += q.fuel_ns;
        p.safety_ns += q.safety_ns;
        p.land_ns += q.land_ns;
        p.reward_ns += q.reward_ns;
        p.observation_ns += q.observation_ns;
    }
    Ok(p)
}

/// The floor set by the observation itself: clearing one copy's image and copying it into the
/// batch buffer `images`, on every thread, as a step must at least do; steps per second.
fn observation_floor(images: &mut [f32], envs: usize) -> f64 {
    let img_len = images.len() / envs;
    let mut scratch: Vec<Vec<f32>> = (0..envs).map(|_| vec![0f32; img_len]).collect();
    let reps = (200_000 / envs).max(1);
    let t = Instant::now();
    for _ in 0..reps {
        use rayon::prelude::*;
        scratch
            .par_iter_mut()
            .zip(images.par_chunks_mut(img_len))
            .for_each(|(s, out)| {
                s.fill(0.0);
                s[7] = 1.0;
                out.copy_from_slice(s);
            });
    }
    (reps * envs) as f64 / t.elapsed().as_secs_f64()
}

/// `env bench`'s figures as text.
fn print_bench(r: &serde_json::Value, parts: &serde_json::Value, a: &BenchArgs, setup_s: f64) {
    let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
    println!(
        "{} copies × {} steps of {} ({} traffic vessels, fuel: {}): {:.0} steps/s on {} threads",
        a.envs,
        a.steps,
        r["scenario"],
        r["traffic_vessels"],
        r["fuel_model"],
        f("steps_per_s"),
        r["threads"]
    );
    println!(
        "one step on one thread: {:.2} µs, of which",
        f("step_us_one_thread")
    );
    for (k, val) in parts.as_object().into_iter().flatten() {
        println!("  {k:<22} {:.2} µs", val.as_f64().unwrap_or(f64::NAN));
    }
    println!(
        "floor (clear and copy the observation only): {:.0} steps/s",
        f("observation_floor_steps_per_s")
    );
    println!(
        "memory: {:.2} MiB per copy, {:.1} MiB shared (land, {} traffic realisations); 64 copies {:.0} MiB; peak RSS {:.0} MiB",
        f("copy_mib"), f("shared_mib"), r["traffic_realisations"], f("memory_64_copies_mib"), f("peak_rss_mib")
    );
    println!("setup (land, traffic) {setup_s:.2} s");
}

#[derive(Serialize)]
struct Mean {
    ar: f64,
    afc: f64,
    ass: f64,
    arrival_rate: f64,
    co2_t: f64,
    min_cpa_nm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    discounted_ar: Option<f64>,
}

impl Mean {
    /// The means over `eps` (the closest approach over the episodes that met a vessel; the
    /// discounted return when it was asked for).
    fn of(eps: &[EpisodeMetrics], discounted: bool) -> Mean {
        let n = eps.len().max(1) as f64;
        let cpas: Vec<f64> = eps.iter().filter_map(|e| e.min_cpa_nm).collect();
        Mean {
            ar: eps.iter().map(|e| e.ar).sum::<f64>() / n,
            afc: eps.iter().map(|e| e.afc).sum::<f64>() / n,
            ass: eps.iter().map(|e| e.ass).sum::<f64>() / n,
            arrival_rate: eps.iter().filter(|e| e.arrived).count() as f64 / n,
            co2_t: eps.iter().map(|e| e.co2_t).sum::<f64>() / n,
            min_cpa_nm: (!cpas.is_empty()).then(|| cpas.iter().sum::<f64>() / cpas.len() as f64),
            discounted_ar: discounted
                .then(|| eps.iter().filter_map(|e| e.discounted_ar).sum::<f64>() / n),
        }
    }
}

/// `eval`'s table: one row per episode, then the means.
fn print_eval(
    a: &EvalArgs,
    world: &World,
    episode: u64,
    label: &str,
    eps: &[EpisodeMetrics],
    mean: &Mean,
) {
    println!(
        "{} on {} ({} traffic seeds from {}, ω = {:.1} nm)",
        label,
        world.scenario.name,
        a.seeds,
        a.first_seed,
        world.scenario.curriculum.omega_nm(episode)
    );
    // The discounted return, a column of its own only when asked for.
    let (dh, dl) = match a.gamma {
        Some(g) => (format!(" discounted (γ = {g}) |"), "---|"),
        None => (String::new(), ""),
    };
    let disc = |d: Option<f64>| d.map(|v| format!(" {v:.2} |")).unwrap_or_default();
    println!("| seed | outcome | AR |{dh} AFC (t) | ASS | arrival vs deadline (min) | CO2 (t) | closest (nm) |");
    println!("|---|---|---|{dl}---|---|---|---|---|");
    for e in eps {
        println!(
            "| {} | {:?} | {:.2} |{} {:.2} | {:.2} | {} | {:.1} | {} |",
            e.seed,
            e.outcome,
            e.ar,
            disc(e.discounted_ar),
            e.afc,
            e.ass,
            e.arrival_vs_deadline_min
                .map(|v| format!("{v:.0}"))
                .unwrap_or_else(|| "–".into()),
            e.co2_t,
            e.min_cpa_nm
                .map(|v| format!("{v:.2}"))
                .unwrap_or_else(|| "–".into())
        );
    }
    println!(
        "| mean | arrival {:.0} % | {:.2} |{} {:.2} | {:.2} | | {:.1} | {} |",
        mean.arrival_rate * 100.0,
        mean.ar,
        disc(mean.discounted_ar),
        mean.afc,
        mean.ass,
        mean.co2_t,
        mean.min_cpa_nm
            .map(|v| format!("{v:.2}"))
            .unwrap_or_else(|| "–".into())
    );
}

pub fn eval(a: EvalArgs) -> Result<()> {
    if a.seeds == 0 {
        bail!("--seeds must be at least 1 (episodes to judge)");
    }
    let run = a
        .run
        .as_ref()
        .map(|d| seaway_agents::train::load_run(d).map(|r| (d, r)))
        .transpose()?;
    if let Some((dir, r)) = &run {
        if r.config.env_version != seaway_sim::ENV_VERSION {
            eprintln!(
                "note: {} was trained in environment version {}; it is judged in version {}",
                dir.display(),
                r.config.env_version,
                seaway_sim::ENV_VERSION
            );
        }
    }
    // A run that trained with a fuel model is judged with it unless --fuel-model says otherwise.
    let mut scn = Scenario::load(&a.scenario)?.held_out_traffic();
    if let Some((_, r)) = &run {
        // The policy acts and observes as it trained (what its action means, what its state
        // holds); the reward is the scenario's own, the paper's for the built-in cases.
        scn.action = r.config.scenario.action.clone();
        scn.observation = r.config.scenario.observation.clone();
    }
    let world = match (&run, &a.fuel_model) {
        (Some((dir, r)), None) => match seaway_agents::train::run_fuel_model(&r.config, dir)? {
            Some(m) => World::with_fuel(scn, Box::new(m))?,
            None => World::new(scn)?,
        },
        _ => World::with_fuel_file(scn, a.fuel_model.as_deref())?,
    };
    seaway_agents::train::check_gamma(a.gamma)?;
    let episode = a.episode.unwrap_or(world.scenario.curriculum.episodes);
    let mut env = NavEnv::new(world.clone())?;
    env.set_discount(a.gamma);
    let seeds: Vec<u64> = (a.first_seed..a.first_seed.saturating_add(a.seeds)).collect();
    let (eps, label): (Vec<EpisodeMetrics>, String) = match (run, &a.policy) {
        (Some((dir, r)), _) => (
            seaway_agents::train::evaluate(&r.agent, world.clone(), &seeds, episode, a.gamma)?,
            format!("{} ({})", dir.display(), r.config.algo),
        ),
        (None, Some(p)) => {
            let mut policy = policy_named(p, &world)?;
            let mut eps = Vec::new();
            for &seed in &seeds {
                eps.push(run_episode(&mut env, policy.as_mut(), seed, episode)?);
            }
            (eps, p.clone())
        }
        (None, None) => bail!("give --policy straight|planner|optimal or --run runs/NAME"),
    };
    let mean = Mean::of(&eps, a.gamma.is_some());
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"scenario": world.scenario.name, "policy": label, "episodes": eps, "mean": mean})
            )?
        );
    } else {
        print_eval(&a, &world, episode, &label, &eps, &mean);
    }
    Ok(())
}
