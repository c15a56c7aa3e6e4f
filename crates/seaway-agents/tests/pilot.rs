//! The navigator `pilot` learns: on a short voyage its training burns less fuel than its own
//! untrained policy, at the same arrival, on traffic training never met.

use seaway_agents::pilot;
use seaway_agents::train::{
    evaluate, load_run, nav_config, new_run_config, run_world, train, Agent, Algo, Overrides,
};
use seaway_sim::scenario::{Scenario, HELD_OUT_SEED0};

/// Three hours east across open water south-west of Sri Lanka (30 nm at 10 kn), traffic dense
/// enough that the safety filter gives way for the untrained policy (with 60 vessels it sailed
/// its plan untouched, the fuel floor: nothing for training to improve on).
fn short_voyage() -> Scenario {
    let mut s = Scenario::named("case1").expect("case1");
    s.name = "short".into();
    s.route.to = [5.6, 79.0];
    s.time.window_h = 3.0;
    s.traffic.vessels = 300;
    s.curriculum.episodes = 40;
    s
}

#[test]
fn training_burns_less_fuel_than_the_untrained_policy_at_equal_arrival() {
    let dir = std::env::temp_dir().join(format!("seaway-pilot-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut agent = nav_config(
        Algo::Ppo,
        &Overrides {
            envs: Some(4),
            n_steps: Some(32),
            batch_size: Some(64),
            ..Overrides::default()
        },
    )
    .unwrap();
    assert!(pilot::agent(&mut agent));
    let scenario = pilot::scenario(short_voyage(), agent.gamma());
    // 2,000 episodes: at 300 the policy still burned 0.4 % more than its start, at 1,000 0.1 %
    // less (the plan's budget), at 2,000 0.9 % less.
    let cfg = new_run_config(Algo::Ppo, scenario, true, 2_000, 3, agent).unwrap();
    std::fs::write(dir.join("config.json"), serde_json::to_vec(&cfg).unwrap()).unwrap();
    // The policy the run starts from: the same seed initialises the same weights.
    let untrained = Agent::new(&cfg.agent, cfg.net, cfg.seed);
    train(&dir, false, &mut ()).unwrap();
    let run = load_run(&dir).unwrap();
    // Judged as the plan judges: held-out traffic, the paper's reward.
    let mut judged = cfg.clone();
    judged.scenario = judged.scenario.held_out_traffic();
    judged.scenario.reward = judged.scenario.reward.papers();
    let world = run_world(&judged, &dir).unwrap();
    let seeds: Vec<u64> = (0..5).map(|k| HELD_OUT_SEED0 + k).collect();
    let ep = cfg.scenario.curriculum.episodes;
    let before = evaluate(&untrained, world.clone(), &seeds, ep, None).unwrap();
    let after = evaluate(&run.agent, world.clone(), &seeds, ep, None).unwrap();
    let mean = |v: &[seaway_sim::env::EpisodeMetrics]| {
        v.iter().map(|m| m.afc).sum::<f64>() / v.len() as f64
    };
    let late = |v: &[seaway_sim::env::EpisodeMetrics]| {
        v.iter()
            .filter_map(|m| m.arrival_vs_deadline_min)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let (b, a) = (mean(&before), mean(&after));
    eprintln!(
        "untrained {b:.4} t (latest {} min), trained {a:.4} t (latest {} min), the plan alone {:.4} t",
        late(&before),
        late(&after),
        world.guide.as_ref().map_or(f64::NAN, |g| g.fuel_t)
    );
    assert!(before.iter().all(|m| m.arrived), "{before:?}");
    assert!(
        after.iter().all(|m| m.arrived),
        "equal arrival: every episode arrives"
    );
    assert!(late(&after) <= 0.0, "and none after the deadline");
    assert!(a < b, "trained {a} t against untrained {b} t");
    let _ = std::fs::remove_dir_all(&dir);
}
