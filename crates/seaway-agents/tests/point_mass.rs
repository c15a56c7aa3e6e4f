//! The agents learn the tiny continuous task (a point mass reaching the origin) within seconds.

use seaway_agents::nets::NetConfig;
use seaway_agents::ppo::{update_rng, Ppo, PpoConfig};
use seaway_sim::gym::{Env, PointMass, ResetOptions};
use seaway_sim::vec_env::Envs;

/// Greedy return and arrival rate over 40 fresh episodes.
fn greedy_score(act: impl Fn(&[f32]) -> Vec<f32>) -> (f64, f64) {
    let (mut total, mut arrived) = (0.0, 0);
    for seed in 10_000..10_040 {
        let mut e = PointMass::default();
        e.reset(seed, ResetOptions::default()).unwrap();
        loop {
            let a = act(e.observation().state);
            let t = e.step(&a).unwrap();
            total += t.reward;
            if t.done() {
                arrived += t.terminated as usize;
                break;
            }
        }
    }
    (total / 40.0, arrived as f64 / 40.0)
}

#[test]
fn ppo_learns_to_reach_the_goal() {
    let t0 = std::time::Instant::now();
    let cfg = PpoConfig {
        n_envs: 8,
        n_steps: 64,
        batch_size: 128,
        epochs: 8,
        learning_rate: 1e-3,
        log_std_init: -0.5,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(cfg.clone(), NetConfig::new(2, None), 2, 7);
    let (before, _) = greedy_score(|s| ppo.greedy(s, &[]));
    let mut envs = Envs::new(
        cfg.n_envs,
        || Ok(Box::new(PointMass::default()) as Box<dyn Env>),
        0,
        0,
        0,
    )
    .unwrap();
    for k in 0..40 {
        let mut rng = update_rng(7, k);
        let r = ppo.collect(&mut envs, &mut rng, |_| {}).unwrap();
        ppo.update(&r, &mut rng);
    }
    let (after, arrival) = greedy_score(|s| ppo.greedy(s, &[]));
    let secs = t0.elapsed().as_secs_f64();
    eprintln!(
        "PPO point mass: greedy return {before:.2} → {after:.2}, arrival {arrival:.2}, {secs:.1} s"
    );
    // Heading straight for the goal scores about 1.7 (start 0.5–1.4 from it, +1 on arrival).
    assert!(
        after >= 1.3,
        "greedy return {after:.2} (before {before:.2})"
    );
    assert!(arrival >= 0.9, "arrival {arrival:.2}");
}

#[test]
fn ddpg_learns_to_reach_the_goal() {
    use seaway_agents::{
        ddpg::{Ddpg, DdpgConfig},
        replay::iter_rng,
    };
    let t0 = std::time::Instant::now();
    let cfg = DdpgConfig {
        n_envs: 4,
        buffer_size: 20_000,
        batch_size: 64,
        learning_rate: 1e-3,
        noise_std: 0.2,
        gamma: 0.95,
        learning_starts: 400,
        steps_per_update: 2,
        iteration_steps: 100,
        ..DdpgConfig::default()
    };
    let mut agent = Ddpg::new(cfg.clone(), NetConfig::new(2, None), 2, 5);
    let mut envs = Envs::new(
        cfg.n_envs,
        || Ok(Box::new(PointMass::default()) as Box<dyn Env>),
        0,
        0,
        0,
    )
    .unwrap();
    let (before, _) = greedy_score(|s| agent.greedy(s, &[]));
    for k in 0..25 {
        agent
            .run(
                &mut envs,
                cfg.iteration_steps,
                &mut iter_rng(5, k),
                &mut |_| {},
            )
            .unwrap();
    }
    let (after, arrival) = greedy_score(|s| agent.greedy(s, &[]));
    let secs = t0.elapsed().as_secs_f64();
    eprintln!("DDPG point mass: greedy return {before:.2} → {after:.2}, arrival {arrival:.2}, {secs:.1} s");
    assert!(
        after >= 1.3,
        "greedy return {after:.2} (before {before:.2})"
    );
    assert!(arrival >= 0.9, "arrival {arrival:.2}");
}
