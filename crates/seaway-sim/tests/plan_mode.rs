//! The `plan` action mode: an action of zero sails the least-fuel plan, a correction is
//! caught up on by the deadline, and the state and spaces say what the action means.

use seaway_sim::env::{NavEnv, World};
use seaway_sim::gym::{Env, ResetOptions};
use seaway_sim::optimal::{plan_voyage, PlanOptions};
use seaway_sim::policy::{run_episode, Planner};
use seaway_sim::scenario::{ActionMode, Scenario};

fn plan_case1() -> Scenario {
    let mut s = Scenario::named("case1").expect("case1").held_out_traffic();
    s.action.mode = ActionMode::Plan;
    s
}

/// Sails an episode through `Env::step` with `correction(k)` as the action.
fn sail(env: &mut NavEnv, seed: u64, correction: impl Fn(usize) -> [f32; 2]) {
    let e = env.world.scenario.curriculum.episodes;
    Env::reset(env, seed, ResetOptions { episode: e }).expect("reset");
    for k in 0.. {
        if Env::step(env, &correction(k)).expect("a step").done() {
            break;
        }
    }
}

#[test]
fn a_zero_correction_sails_the_plan_and_arrives_inside_the_margin() {
    let s = plan_case1();
    let margin_min = s.action.plan_margin_min;
    let w = World::new(s).expect("world");
    let guide = w.guide.clone().expect("plan mode plans");
    let mut env = NavEnv::new(w.clone()).expect("env");
    // A realisation the plan sails through without a casualty (the guide is blind too).
    sail(&mut env, 1_000_000, |_| [0.0, 0.0]);
    let m = env.metrics.clone();
    assert!(m.arrived, "{:?}", m.outcome);
    assert_eq!(
        m.afc, guide.fuel_t,
        "the environment charges the plan's fuel"
    );
    assert_eq!(m.steps, guide.steps);
    assert_eq!(
        m.arrival_vs_deadline_min,
        Some(-margin_min),
        "the plan reaches the destination at the deadline less the margin"
    );
    let end = m.track.last().unwrap();
    let to = w.scenario.to();
    let left = seaway_core::geo::LatLon::new(end[0], end[1]).distance_nm(to);
    assert!(
        left < 0.3,
        "the last step ends {left} nm from the destination"
    );
    // Against the least-fuel plan timed to the deadline, the margin costs a little fuel.
    let best = plan_voyage(&w, &PlanOptions::default()).expect("a plan");
    assert!(
        m.afc > best.fuel_t && m.afc < best.fuel_t * 1.04,
        "{} t against {} t",
        m.afc,
        best.fuel_t
    );
}

#[test]
fn a_turn_away_is_caught_up_on_by_the_deadline() {
    let w = World::new(plan_case1()).expect("world");
    let mut env = NavEnv::new(w.clone()).expect("env");
    sail(&mut env, 1_000_000, |_| [0.0, 0.0]);
    let on_plan = env.metrics.clone();
    // Three steps 30° to starboard of the plan an hour out, then back to the plan: the guide
    // steers back for its waypoint and speeds up for the rest of the voyage.
    sail(&mut env, 1_000_000, |k| {
        if (6..9).contains(&k) {
            [30.0, 0.0]
        } else {
            [0.0, 0.0]
        }
    });
    let turned = env.metrics.clone();
    assert!(turned.arrived, "{:?}", turned.outcome);
    let t = turned.arrival_vs_deadline_min.expect("arrived");
    assert!(t <= 0.0, "caught up by the deadline: {t} min");
    assert!(turned.distance_nm > on_plan.distance_nm);
    assert!(turned.afc > on_plan.afc, "the detour costs fuel");
    assert!(
        turned.afc < on_plan.afc * 1.05,
        "and not much: {} t against {} t",
        turned.afc,
        on_plan.afc
    );
}

#[test]
fn the_state_carries_the_plans_command_and_the_action_space_is_a_correction() {
    let s = plan_case1();
    let direct = s.observation.state_dim();
    assert_eq!(s.state_dim(), direct + 2);
    let w = World::new(s).expect("world");
    let mut env = NavEnv::new(w.clone()).expect("env");
    Env::reset(&mut env, 0, ResetOptions::default()).expect("reset");
    let space = Env::observation_space(&env);
    assert_eq!(space.state.dim(), direct + 2);
    let o = Env::observation(&env);
    assert_eq!(o.state.len(), direct + 2);
    assert!(space.state.contains(o.state));
    let cmd = env.plan_command().expect("plan mode");
    let own = &w.scenario.own_ship;
    assert_eq!(o.state[direct + 1], (cmd.stw_kn / own.stw_max_kn) as f32);
    let a = Env::action_space(&env);
    assert_eq!(a.low, vec![-own.max_turn_deg as f32, -2.0]);
    assert_eq!(a.high, vec![own.max_turn_deg as f32, 2.0]);
    // The paper's mode has neither.
    let paper = NavEnv::new(World::new(Scenario::named("case1").unwrap()).unwrap()).unwrap();
    assert!(paper.plan_command().is_none());
    assert_eq!(Env::action_space(&paper).low[1], own.stw_min_kn as f32);
}

#[test]
fn bad_plan_settings_name_their_field() {
    let base = Scenario::named("case1").unwrap().to_toml();
    for (line, field) in [
        ("plan_margin_min = -5.0", "action.plan_margin_min"),
        ("plan_margin_min = 5000.0", "action.plan_margin_min"),
        ("speed_range_kn = 0.0", "action.speed_range_kn"),
    ] {
        let text = format!("{base}\n[action]\nmode = \"plan\"\n{line}\n");
        let e = Scenario::from_toml(&text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{e}");
    }
    let text = format!("{base}\n[reward.extra]\n");
    assert!(Scenario::from_toml(&text, "x.toml").is_err());
}

#[test]
fn the_safety_weight_and_close_quarters_charge_change_the_reward_by_their_terms() {
    let paper = Scenario::named("case1").unwrap().held_out_traffic();
    let mut heavy = paper.clone();
    heavy.reward.shaping.safety_weight = 10.0;
    heavy.reward.shaping.close_quarters_penalty = 2.0;
    assert_eq!(heavy.reward.papers(), paper.reward);
    let run = |s: Scenario| {
        let w = World::new(s).unwrap();
        let mut env = NavEnv::new(w.clone()).unwrap();
        run_episode(&mut env, &mut Planner::default(), 1_000_003, 500).unwrap()
    };
    let (a, b) = (run(paper), run(heavy));
    assert_eq!(a.afc, b.afc, "the same voyage");
    let cq: u32 = a.close_quarters.values().sum();
    assert!(a.ass > 0.0 && cq > 0, "the voyage meets traffic");
    let want = 9.0 * a.ass + 2.0 * f64::from(cq);
    assert!(
        ((a.ar - b.ar) - want).abs() < 1e-6,
        "AR {} − {} against 9·ASS + 2·close quarters = {want}",
        a.ar,
        b.ar
    );
}

#[test]
fn a_correction_inside_the_dead_band_is_none_and_one_outside_starts_from_zero() {
    let mut s = plan_case1();
    s.action.deadband = 0.5;
    let w = World::new(s).expect("world");
    let mut env = NavEnv::new(w.clone()).expect("env");
    sail(&mut env, 1_000_000, |_| [0.0, 0.0]);
    let on_plan = env.metrics.clone();
    // 14° of a 30° range, 0.9 of 2 kn: inside the band of 15° and 1 kn.
    sail(&mut env, 1_000_000, |_| [14.0, -0.9]);
    assert_eq!(
        env.metrics.track, on_plan.track,
        "the plan's voyage, step for step"
    );
    // Just past the band's edge the correction is small: the first step turns by 0.2°
    // ((15.1 − 15) / 0.5) more than the plan's.
    let e = w.scenario.curriculum.episodes;
    Env::reset(&mut env, 1_000_000, ResetOptions { episode: e }).unwrap();
    let plan = env.plan_command().unwrap();
    let h0 = env.state.heading_deg;
    Env::step(&mut env, &[15.1, 0.0]).unwrap();
    let turned = seaway_core::geo::angle_diff_deg(h0, env.state.heading_deg);
    assert!(
        (turned - (plan.dpsi_deg + 0.2)).abs() < 1e-3,
        "{turned} vs {}",
        plan.dpsi_deg
    );
}

#[test]
fn the_near_miss_charge_grows_with_its_weight_and_leaves_the_voyage_alone() {
    let paper = Scenario::named("case1").unwrap().held_out_traffic();
    let with = |w: f64| {
        let mut s = paper.clone();
        s.reward.shaping.near_miss_weight = w;
        s.reward.shaping.near_miss_nm = 1.0;
        assert_eq!(s.reward.papers(), paper.reward);
        let w = World::new(s).unwrap();
        let mut env = NavEnv::new(w.clone()).unwrap();
        run_episode(&mut env, &mut Planner::default(), 1_000_003, 500).unwrap()
    };
    let (a, b, c) = (with(0.0), with(1.0), with(3.0));
    assert_eq!(a.afc, c.afc, "the same voyage");
    assert!(
        a.min_cpa_nm.unwrap() < 1.0,
        "the voyage ends a step within 1 nm of a vessel: {:?}",
        a.min_cpa_nm
    );
    let (one, three) = (a.ar - b.ar, a.ar - c.ar);
    assert!(one > 0.0, "a near miss is charged: {one}");
    assert!(
        (three - 3.0 * one).abs() < 1e-9,
        "{three} against 3 × {one}"
    );
}

#[test]
fn the_closest_approach_during_a_step_is_between_its_ends() {
    use seaway_core::geo::LatLon;
    use seaway_sim::env::step_closest_nm;
    let p = |lat: f64, lon: f64| LatLon {
        lat_deg: lat,
        lon_deg: lon,
    };
    // Crossing at right angles through the same point at mid-step: they meet.
    let (a0, a1) = (p(5.6, 79.0), p(5.6, 79.04));
    let (b0, b1) = (p(5.58, 79.02), p(5.62, 79.02));
    assert!(step_closest_nm(a0, a1, b0, b1) < 1e-6);
    // The ends are 1.2 nm apart each way, yet they meet between them: an end-of-step check
    // misses it.
    assert!(step_closest_nm(a0, a1, b0, b1) < 0.01 && a1.distance_nm(b1) > 1.0);
    // Side by side on parallel courses 0.5 nm apart: 0.5 nm throughout.
    let off = 0.5 / 60.0;
    let d = step_closest_nm(a0, a1, p(5.6 + off, 79.0), p(5.6 + off, 79.04));
    assert!((d - 0.5).abs() < 1e-3, "{d}");
    // Opening: the closest is at the start.
    let d = step_closest_nm(a0, a1, p(5.6 + off, 79.0), p(5.6 + off, 78.96));
    assert!((d - 0.5).abs() < 1e-3, "{d}");
}

#[test]
fn the_turn_charge_grows_with_its_weight_and_spares_the_plan_the_dead_band_and_the_speed() {
    let mut paper = plan_case1();
    paper.action.deadband = 0.1;
    let max_deg = paper.own_ship.max_turn_deg as f32;
    let range_kn = paper.action.speed_range_kn as f32;
    let with = |w: f64, correction: [f32; 2]| {
        let mut s = paper.clone();
        s.reward.shaping.turn_weight = w;
        let mut env = NavEnv::new(World::new(s).unwrap()).unwrap();
        sail(&mut env, 1_000_000, |_| correction);
        env.metrics.clone()
    };
    // Sailing the plan, a turn inside the dead band or a speed correction cost nothing.
    for c in [[0.0, 0.0], [0.05 * max_deg, 0.0], [0.0, -0.35 * range_kn]] {
        let (free, charged) = (with(0.0, c), with(2.0, c));
        assert_eq!(free.ar, charged.ar, "{c:?}");
        assert_eq!(free.afc, charged.afc);
    }
    // A turn to starboard every step, which the plan's follower steers back from.
    let turn = [0.3 * max_deg, 0.0];
    let (a, b, c) = (with(0.0, turn), with(1.0, turn), with(3.0, turn));
    assert_eq!(a.afc, c.afc, "the same voyage");
    assert_eq!(a.steps, c.steps);
    let (one, three) = (a.ar - b.ar, a.ar - c.ar);
    let per_step = one / a.steps as f64;
    // At most (0.3 − 0.1) / 0.9 of the limit once the dead band is taken off (less where
    // the sum with the plan's own turn reaches the limit).
    let beyond = (0.3 - 0.1) / 0.9;
    assert!(
        per_step > 0.5 * beyond && per_step <= beyond + 1e-9,
        "{per_step} a step against {beyond}"
    );
    assert!(
        (three - 3.0 * one).abs() < 1e-9,
        "{three} against 3 × {one}"
    );
}

#[test]
fn the_turn_charge_needs_the_plan_mode() {
    let mut s = Scenario::named("case1").unwrap();
    s.reward.shaping.turn_weight = 1.0;
    let err = s.validate("case1").unwrap_err().to_string();
    assert!(err.contains("reward.shaping.turn_weight"), "{err}");
    assert!(err.contains("plan"), "{err}");
}

/// A destination left close abeam past the plan's voyage (the arrival circle just missed after
/// giving way) is reached in a few steps: turning for it at the top speed the guide then asks
/// would circle it for ever, so the guide turns round slowly, the far way round where the
/// destination lies inside even the slow circle.
#[test]
fn a_destination_missed_close_abeam_is_reached_without_circling() {
    let w = World::new(plan_case1()).expect("world");
    let to = w.scenario.to();
    for (abeam_nm, stw_kn) in [(2.0, 15.0), (1.5, 12.0), (3.0, 15.0)] {
        let mut env = NavEnv::new(w.clone()).expect("env");
        let e = env.world.scenario.curriculum.episodes;
        Env::reset(&mut env, 1_000_000, ResetOptions { episode: e }).expect("reset");
        // Past the destination's meridian, heading east, `abeam_nm` north of it, late (the
        // guide then asks the ship's top speed).
        let heading = 90.0;
        env.state.pos = to.destination(0.0, abeam_nm).destination(90.0, 0.3);
        env.state.heading_deg = heading;
        env.state.cog_deg = heading;
        env.state.stw_kn = stw_kn;
        env.state.sog_kn = stw_kn;
        env.k = env.world.max_steps - 40;
        env.time_ms = env.world.scenario.start_ms() + env.k as i64 * env.world.scenario.step_ms();
        let mut steps = 0;
        loop {
            let t = Env::step(&mut env, &[0.0, 0.0]).expect("a step");
            steps += 1;
            if t.done() {
                break;
            }
        }
        assert_eq!(
            env.metrics.outcome,
            seaway_sim::env::Outcome::Arrival,
            "{abeam_nm} nm abeam at {stw_kn} kn"
        );
        assert!(steps <= 14, "{abeam_nm} nm abeam: {steps} steps to arrive");
    }
}
