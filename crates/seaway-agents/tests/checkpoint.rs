//! A checkpoint round-trip gives the same actions, and a run folder trains and evaluates.

use seaway_agents::nets::NetConfig;
use seaway_agents::ppo::{Ppo, PpoConfig};
use seaway_agents::train::{save_checkpoint, RunState};

#[test]
fn checkpoint_round_trip_gives_the_same_actions() {
    let dir = std::env::temp_dir().join(format!("seaway-ckpt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let net = NetConfig::new(9, Some([3, 64, 64]));
    let a = Ppo::new(PpoConfig::default(), net, 2, 1);
    let state = RunState {
        updates: 3,
        ..Default::default()
    };
    let a = seaway_agents::train::Agent::Pg(Box::new(a));
    save_checkpoint(&dir, &a, &state).unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.join("checkpoint")).unwrap(),
        "ckpt-000003"
    );
    // Another seed initialises other weights; loading the checkpoint restores a's.
    let states: Vec<f32> = (0..18).map(|i| (i as f32 * 0.37).sin()).collect();
    let images: Vec<f32> = (0..2 * 3 * 64 * 64)
        .map(|i| if i % 97 == 0 { 1.0 } else { 0.0 })
        .collect();
    let b = Ppo::new(PpoConfig::default(), net, 2, 2);
    assert_ne!(a.greedy(&states, &images), b.greedy(&states, &images));
    std::fs::write(
        dir.join("config.json"),
        serde_json::to_vec(
            &seaway_agents::train::new_run_config(
                seaway_agents::train::Algo::Ppo,
                seaway_sim::scenario::Scenario::named("case1").unwrap(),
                true,
                10,
                2,
                seaway_agents::train::AgentConfig::Ppo(PpoConfig::default()),
            )
            .unwrap(),
        )
        .unwrap(),
    )
    .unwrap();
    let loaded = seaway_agents::train::load_run(&dir).unwrap();
    assert_eq!(loaded.state, state);
    assert_eq!(
        a.greedy(&states, &images),
        loaded.agent.greedy(&states, &images),
        "same weights, same actions"
    );
    let (seaway_agents::train::Agent::Pg(a), seaway_agents::train::Agent::Pg(b)) =
        (&a, &loaded.agent)
    else {
        panic!("a PPO run loads as PPO");
    };
    assert_eq!(
        a.infer(&states, &images),
        b.infer(&states, &images),
        "same actor and critic"
    );
}

/// A run is judged only on a scenario whose observation it was trained on: a ten-value state
/// (with `time_to_deadline`) given to a nine-value network is refused, saying both shapes.
#[test]
fn a_run_refuses_a_scenario_of_another_observation() {
    use seaway_sim::scenario::Scenario;
    let mut s = Scenario::named("case1").unwrap();
    s.traffic.vessels = 10;
    s.traffic.seed_pool = 1;
    let nine = NetConfig::new(9, Some([3, 64, 64]));
    let agent = seaway_agents::train::Agent::new(
        &seaway_agents::train::AgentConfig::Ppo(PpoConfig::default()),
        nine,
        0,
    );
    let world = |s: &Scenario| seaway_sim::env::World::new(s.clone()).unwrap();
    let ok = seaway_agents::train::evaluate(&agent, world(&s), &[0], 0, None).unwrap();
    assert_eq!(ok.len(), 1);
    s.observation.time_to_deadline = true;
    let e = seaway_agents::train::evaluate(&agent, world(&s), &[0], 0, None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("(10 state values, a 3×64×64 image)")
            && e.contains("trained on (9 state values"),
        "{e}"
    );
}
