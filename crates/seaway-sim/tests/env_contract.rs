//! The environment's contract: the checker passes on every scenario and wrapper, the same
//! scenario, seed and actions give bit-identical observations and rewards (also across thread
//! counts of the vectorised environment), and the traffic image of a known scene has its
//! occupancy, SOG and COG in the right pixels; the fuel model sees the distance over its own
//! records' interval, so that a trained model's fuel rises with speed.

use seaway_core::geo::LatLon;
use seaway_core::track::{Track, TrackPoint, VesselStatic};
use seaway_sim::env::{render_image, threat_features, Action, NavEnv, World};
use seaway_sim::gym::{check_env, AutoReset, Env, EpisodeStats, ResetOptions};
use seaway_sim::motion::OwnShipState;
use seaway_sim::safety::{safe_distance_nm, ShipKinematics};
use seaway_sim::scenario::{DestinationSlots, Scenario, ThreatMotion};
use seaway_sim::traffic::TrafficFrames;
use seaway_sim::vec_env::Envs;

fn world(case: &str, vessels: usize) -> std::sync::Arc<World> {
    let mut s = Scenario::named(case).unwrap();
    s.traffic.vessels = vessels;
    s.traffic.seed_pool = 4;
    World::new(s).unwrap()
}

#[test]
fn checker_passes_on_every_scenario_and_wrapper() {
    for case in ["case1", "case2", "case3"] {
        let w = world(case, 120);
        let r = check_env(&mut NavEnv::new(w.clone()).unwrap(), 0, 400).unwrap();
        assert!(
            r.episodes_ended >= 1,
            "{case}: no episode ended in 400 steps"
        );
        let mut stats = EpisodeStats::new(NavEnv::new(w.clone()).unwrap());
        check_env(&mut stats, 1, 400).unwrap();
        let mut auto = AutoReset::new(EpisodeStats::new(NavEnv::new(w).unwrap()), 1);
        let r = check_env(&mut auto, 2, 400).unwrap();
        assert!(r.episodes_ended >= 1, "{case}");
    }
}

/// Observations (state and image bits) and rewards of an episode driven by a fixed weave.
fn trace(w: std::sync::Arc<World>, seed: u64) -> (Vec<u32>, Vec<u64>) {
    let mut env = NavEnv::new(w).unwrap();
    Env::reset(&mut env, seed, ResetOptions { episode: 3 }).unwrap();
    let mut bits = Vec::new();
    let mut rewards = Vec::new();
    for k in 0..150 {
        let a = [((k % 9) as f32 - 4.0) * 5.0, 8.0 + (k % 5) as f32];
        let t = Env::step(&mut env, &a).unwrap();
        rewards.push(t.reward.to_bits());
        let o = Env::observation(&env);
        bits.extend(o.state.iter().map(|v| v.to_bits()));
        bits.extend(o.image.iter().map(|v| v.to_bits()));
        if t.done() {
            break;
        }
    }
    (bits, rewards)
}

#[test]
fn same_scenario_seed_and_actions_are_bit_identical() {
    // Two worlds built independently: nothing may depend on construction order or addresses.
    let a = trace(world("case2", 200), 5);
    let b = trace(world("case2", 200), 5);
    assert_eq!(a.1, b.1, "rewards");
    assert!(a.0 == b.0, "observations differ");
    // Another seed plays other traffic.
    let w = world("case2", 200);
    let first_ship = |seed| {
        let mut env = NavEnv::new(w.clone()).unwrap();
        env.reset(seed, 0).unwrap();
        env.traffic().frame(0).ships[0].pos
    };
    assert_ne!(first_ship(5), first_ship(6));
    assert_eq!(
        first_ship(5),
        first_ship(9),
        "seeds 5 and 9 share a realisation of the pool of 4"
    );

    // The vectorised environment gives the same on one thread as on two.
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let w = world("case1", 150);
            let mut v: Envs<NavEnv> = Envs::new(6, || NavEnv::new(w.clone()), 0, 0, 0).unwrap();
            let mut out = Vec::new();
            for k in 0..160 {
                let acts: Vec<f32> = (0..6)
                    .flat_map(|i| [((k + i) % 7) as f32 * 3.0 - 9.0, 9.0 + i as f32])
                    .collect();
                v.step(&acts).unwrap();
                out.extend(v.rewards.iter().map(|r| r.to_bits() as u64));
                out.extend(v.images.iter().step_by(97).map(|x| x.to_bits() as u64));
                out.extend(v.states.iter().map(|x| x.to_bits() as u64));
            }
            out
        })
    };
    assert!(run(1) == run(2), "thread count changed the results");
}

fn target(lat: f64, lon: f64, sog_kn: f64, cog_deg: f64) -> Track {
    Track {
        track_id: 1,
        mmsi: 1,
        vessel: VesselStatic {
            length_m: Some(180.0),
            beam_m: Some(28.0),
            ..Default::default()
        },
        points: (0..3)
            .map(|k| TrackPoint {
                time_ms: k * 3_600_000,
                lat_deg: lat,
                lon_deg: lon,
                sog_kn,
                cog_deg,
                heading_deg: None,
            })
            .collect(),
    }
}

/// Case 1 with one threat slot, and an own ship in open sea sailing north at 12 kn.
fn threat_scene() -> (Scenario, ShipKinematics) {
    let mut s = Scenario::named("case1").unwrap();
    s.observation.threats = 1;
    let own = ShipKinematics {
        pos: LatLon::new(4.0, 84.0),
        sog_kn: 12.0,
        cog_deg: 0.0,
        loa_m: s.own_ship.loa_m,
        beam_m: s.own_ship.beam_m,
    };
    (s, own)
}

/// A vessel that reports one motion and sails another: the threat slot predicts its closest
/// approach from the report, or from its last displacement where asked and where there is one.
#[test]
fn the_threat_slot_predicts_from_the_report_or_the_displacement() {
    let (mut s, own) = threat_scene();
    let own_pos = own.pos;
    // Open sea; the own ship sails north at 12 kn. At step 1 the vessel lies 2 nm east and
    // 1 nm north of it and reports 12 kn north (no relative motion: DCPA the range, now), but
    // its positions move west 2 nm a step (12 kn).
    let mut tr = target(0.0, 0.0, 12.0, 0.0);
    for (k, p) in tr.points.iter_mut().enumerate() {
        let at = own_pos
            .destination(0.0, 1.0)
            .destination(90.0, 4.0 - 2.0 * k as f64);
        (p.time_ms, p.lat_deg, p.lon_deg) = (k as i64 * 600_000, at.lat_deg, at.lon_deg);
    }
    let frames = TrafficFrames::build(&[tr], 0, 600_000, 3, s.region.bbox());
    let t = ShipKinematics {
        loa_m: 180.0,
        beam_m: 28.0,
        ..own
    };
    let d2 = 2.0 * safe_distance_nm(&own, &t, s.safety.tau, s.safety.d_safe_floor_nm);
    assert!(d2 > 0.8, "the DCPA below must not be clamped");
    let slot = |s: &Scenario, k: usize| {
        let mut out = Vec::new();
        threat_features(&mut out, s, &frames, k, &own, 0.0, &mut Vec::new());
        assert_eq!(out.len(), 5);
        out
    };
    let close = |a: f32, b: f64, what: &str| {
        assert!((f64::from(a) - b).abs() < 5e-3, "{what}: {a} against {b}")
    };
    // Reported: bearing atan(2/1) to starboard, √5 nm off, DCPA the range, TCPA now.
    let r = slot(&s, 1);
    let range = 5f64.sqrt();
    close(r[0], 2.0 / range, "sin bearing");
    close(r[1], 1.0 / range, "cos bearing");
    close(r[2], range / 5.0, "range");
    close(r[3].abs(), (range / d2).min(1.0), "DCPA");
    close(r[4], 0.0, "TCPA");
    // Displaced: relative motion 12 kn west and 12 kn south, so the closest approach is
    // 1/√2 nm off, 7.5 minutes on, the vessel passing astern (clockwise: positive).
    s.observation.threat_motion = ThreatMotion::Displaced;
    let d = slot(&s, 1);
    assert_eq!(
        &d[..3],
        &r[..3],
        "bearing and range do not depend on the motion"
    );
    close(d[3], 0.5f64.sqrt() / d2, "DCPA");
    close(d[4], 7.5 / 60.0, "TCPA");
    // At the first frame there is no displacement yet: the report stands in.
    let mut reported = s.clone();
    reported.observation.threat_motion = ThreatMotion::Reported;
    assert_eq!(slot(&reported, 0), slot(&s, 0));
    // Asked for without threat slots, it is refused by name.
    s.observation.threats = 0;
    let e = s.validate("case1").unwrap_err().to_string();
    assert!(e.contains("observation.threat_motion"), "{e}");
}

/// The threat slots see the image's square window by default, or the circle of
/// `observation.threat_range_nm`, and give the range over what they see.
#[test]
fn the_threat_slots_see_the_window_or_their_own_range() {
    let (mut s, own) = threat_scene();
    let own_pos = own.pos;
    let slot = |s: &Scenario, at: LatLon| {
        let frames = TrafficFrames::build(
            &[target(at.lat_deg, at.lon_deg, 12.0, 180.0)],
            0,
            600_000,
            3,
            s.region.bbox(),
        );
        let mut out = Vec::new();
        threat_features(&mut out, s, &frames, 1, &own, 0.0, &mut Vec::new());
        out
    };
    let empty = vec![0.0, 0.0, 1.0, 1.0, 1.0];
    // 8 nm ahead, met head-on: outside the 10-nm window, so unseen by default.
    let ahead = own_pos.destination(0.0, 8.0);
    assert_eq!(slot(&s, ahead), empty);
    s.observation.threat_range_nm = 12.0;
    let seen = slot(&s, ahead);
    assert!((seen[2] - 8.0 / 12.0).abs() < 1e-3, "{seen:?}");
    assert!(seen[4] > 0.0 && seen[4] < 1.0, "closing: {seen:?}");
    // 4.5 nm north and 4.5 nm east: in the square window, but 6.4 nm off, outside a 6-nm
    // circle.
    let corner = own_pos.destination(0.0, 4.5).destination(90.0, 4.5);
    s.observation.threat_range_nm = 0.0;
    let in_square = slot(&s, corner);
    assert_ne!(in_square, empty);
    assert_eq!(
        in_square[2], 1.0,
        "past the half-side: the range reads full"
    );
    s.observation.threat_range_nm = 6.0;
    assert_eq!(slot(&s, corner), empty);
    // Bad values and the range without slots are refused by name.
    for bad in [-1.0, f64::NAN] {
        s.observation.threat_range_nm = bad;
        let e = s.validate("case1").unwrap_err().to_string();
        assert!(e.contains("observation.threat_range_nm"), "{e}");
    }
    s.observation.threat_range_nm = 12.0;
    s.observation.threats = 0;
    let e = s.validate("case1").unwrap_err().to_string();
    assert!(e.contains("observation.threat_range_nm"), "{e}");
}

#[test]
fn known_scene_rasterises_to_hand_computed_pixels() {
    let mut s = Scenario::named("case1").unwrap();
    let p = s.observation.pixels;
    assert_eq!((p, s.observation.window_nm), (64, 10.0));
    let px_nm = 10.0 / 64.0;
    // Open sea far from land; a target 2 nm north and 1 nm east of the own ship.
    let own_pos = LatLon::new(4.0, 84.0);
    let t_pos = own_pos.destination(0.0, 2.0).destination(90.0, 1.0);
    let frames = TrafficFrames::build(
        &[target(t_pos.lat_deg, t_pos.lon_deg, 15.0, 180.0)],
        0,
        600_000,
        3,
        s.region.bbox(),
    );
    let mask = seaway_core::land::Land::embedded().mask(s.region.bbox(), 0.01);
    let own = OwnShipState {
        pos: own_pos,
        heading_deg: 90.0,
        stw_kn: 12.0,
        sog_kn: 12.0,
        cog_deg: 90.0,
    };
    let mut img = vec![0f32; 3 * p * p];
    let mut near = Vec::new();
    let on = |img: &[f32]| {
        (0..p * p)
            .filter(|&i| img[i] > 0.0)
            .map(|i| (i / p, i % p))
            .collect::<Vec<_>>()
    };

    // North-up: column (1 + 5) / px, row (5 − 2) / px.
    render_image(&mut img, &s, &mask, &frames, 1, &own, &mut near);
    let (row, col) = ((3.0 / px_nm) as usize, (6.0 / px_nm) as usize);
    assert_eq!((row, col), (19, 38));
    assert_eq!(on(&img), vec![(row, col)]);
    let at = row * p + col;
    assert_eq!(img[p * p + at], 0.5, "SOG 15 kn / 30 kn");
    assert_eq!(img[2 * p * p + at], 1.0, "COG 180°: (1 − cos 180°) / 2");
    assert_eq!(img.iter().filter(|v| **v != 0.0).count(), 3);

    // Heading-up with the own ship heading east: the target lies 2 nm to port, 1 nm ahead, and
    // its course is 90° relative.
    s.observation.heading_up = true;
    render_image(&mut img, &s, &mask, &frames, 1, &own, &mut near);
    let (row, col) = ((4.0 / px_nm) as usize, (3.0 / px_nm) as usize);
    assert_eq!(on(&img), vec![(row, col)]);
    let at = row * p + col;
    assert!((img[2 * p * p + at] - 0.5).abs() < 1e-6);

    // Off Colombo the occupancy channel shows the land, pixel by pixel as the coastline says.
    s.observation.heading_up = false;
    let coast = OwnShipState {
        pos: LatLon::new(6.93, 79.80),
        ..own
    };
    let none = TrafficFrames::build(&[], 0, 600_000, 3, s.region.bbox());
    render_image(&mut img, &s, &mask, &none, 1, &coast, &mut near);
    let land = seaway_core::land::Land::embedded();
    let nm_per_deg = 60.0;
    let (mut agree, mut land_px) = (0, 0);
    for r in 0..p {
        for c in 0..p {
            let e = (c as f64 + 0.5) * px_nm - 5.0;
            let n = 5.0 - (r as f64 + 0.5) * px_nm;
            let q = LatLon::new(
                coast.pos.lat_deg + n / nm_per_deg,
                coast.pos.lon_deg + e / (nm_per_deg * coast.pos.lat_deg.to_radians().cos()),
            );
            let exact = land.contains(q);
            land_px += exact as usize;
            agree += (exact == (img[r * p + c] == 1.0)) as usize;
        }
    }
    assert!(land_px > 200 && land_px < 3000, "{land_px} land pixels");
    assert!(
        agree as f64 >= 0.98 * (p * p) as f64,
        "{agree} of {} agree",
        p * p
    );
}

#[test]
fn destination_slots_point_at_the_destination_or_hold_its_position() {
    // Relative: a vector towards the destination of length tanh(d / 20 nm).
    let relative = |case: &str| {
        let mut s = Scenario::named(case).unwrap();
        s.traffic.vessels = 20;
        s.traffic.seed_pool = 1;
        s.observation.destination = DestinationSlots::Relative;
        World::new(s).unwrap()
    };
    let w = relative("case1");
    let mut env = NavEnv::new(w.clone()).unwrap();
    env.reset(0, 0).unwrap();
    let (from, to) = (w.scenario.from(), w.scenario.to());
    let d_nm = from.distance_nm(to);
    let s = env.observation().state.clone();
    let len = (s[2] as f64).hypot(s[3] as f64);
    assert!((len - (d_nm / 20.0).tanh()).abs() < 1e-5, "length {len}");
    // Case 1 runs east and a little north: east component dominant, north positive.
    assert!(s[3] > 0.9 && s[2] > 0.0 && s[2] < 0.2, "{s:?}");
    // Case 3 runs west and a little south: the components change sign.
    let w3 = relative("case3");
    let mut e3 = NavEnv::new(w3).unwrap();
    e3.reset(0, 0).unwrap();
    let s3 = e3.observation().state.clone();
    assert!(s3[3] < -0.9 && s3[2] < 0.0, "{s3:?}");
    // Absolute (the paper's): the destination in the same frame as the own position.
    let mut sc = w.scenario.clone();
    sc.observation.destination = DestinationSlots::Absolute;
    let wa = World::new(sc).unwrap();
    let mut ea = NavEnv::new(wa.clone()).unwrap();
    ea.reset(0, 0).unwrap();
    let a = ea.observation().state.clone();
    assert_eq!(&a[..2], &s[..2], "own position unchanged");
    assert!(
        a[3] > a[1],
        "the destination lies east of the start in the route frame"
    );
    let space = Env::observation_space(&ea);
    assert!(space.state.low[2] < 0.0 && space.state.high[3] > 1.0 - 1e-6);
}

#[test]
fn the_time_to_deadline_slot_counts_down_the_window() {
    let mut s = Scenario::named("case1").unwrap();
    s.traffic.vessels = 20;
    s.traffic.seed_pool = 1;
    // Off (the paper's state): nine values, and no slot in the space.
    let w = World::new(s.clone()).unwrap();
    let mut env = NavEnv::new(w).unwrap();
    env.reset(0, 0).unwrap();
    assert_eq!(env.observation().state.len(), 9);
    assert_eq!(Env::observation_space(&env).state.dim(), 9);
    let nine = env.observation().state.clone();
    // On: the same nine values, then the time left over the window, from 1 down by one step
    // (10 min of 21 h) each step, and below 0 past the deadline.
    s.observation.time_to_deadline = true;
    let w = World::new(s.clone()).unwrap();
    let mut env = NavEnv::new(w).unwrap();
    env.reset(0, 0).unwrap();
    let space = Env::observation_space(&env);
    assert_eq!(space.state.dim(), 10);
    assert_eq!(&env.observation().state[..9], &nine[..]);
    assert_eq!(env.observation().state[9], 1.0);
    let per_step = 10.0 / (21.0 * 60.0);
    for k in 1..=140 {
        // Along the route at the slowest speed, so the ship is still at sea after the
        // deadline (step 126).
        let st = env.step(along_slots(&env, 6.0));
        let left = env.observation().state[9] as f64;
        assert!(
            (left - (1.0 - k as f64 * per_step)).abs() < 1e-6,
            "step {k}: {left}"
        );
        assert!(space.state.contains(&env.observation().state), "step {k}");
        if st.terminated || st.truncated {
            panic!("episode ended at step {k}: {:?}", st.outcome);
        }
    }
    assert!(env.observation().state[9] < 0.0);
    check_env(&mut env, 3, 300).unwrap();
}

/// Steers where the state's destination slots point (within the 30° turn limit) at `stw_kn`.
fn along_slots(env: &NavEnv, stw_kn: f64) -> Action {
    let st = &env.observation().state;
    let want = (st[3] as f64).atan2(st[2] as f64).to_degrees();
    Action {
        dpsi_deg: seaway_core::geo::angle_diff_deg(env.state.heading_deg, want).clamp(-30.0, 30.0),
        stw_kn,
    }
}

/// Sails at 14 kn steering wherever the state's destination slots point; how it ended.
fn follow_slots(env: &mut NavEnv) -> seaway_sim::env::Outcome {
    loop {
        let r = env.step(along_slots(env, 14.0));
        if r.terminated || r.truncated {
            return r.outcome;
        }
    }
}

#[test]
fn steering_along_the_waypoint_slots_rounds_sri_lanka_in_case2() {
    // Case 2's straight line crosses Sri Lanka. In `waypoint` mode the destination slots point
    // along a land-avoiding route: a ship that just steers where they point arrives.
    let mut s = Scenario::named("case2").unwrap();
    s.traffic.vessels = 20;
    s.traffic.seed_pool = 1;
    s.observation.destination = DestinationSlots::Waypoint;
    let w = World::new(s).unwrap();
    assert!(
        w.route.len() > 2,
        "a route with turning points: {:?}",
        w.route
    );
    let mut env = NavEnv::new(w.clone()).unwrap();
    env.reset(0, w.scenario.curriculum.episodes).unwrap();
    // The distance to go (the reward's d) runs along the route: longer than the straight line.
    let route_nm: f64 = w.route.windows(2).map(|l| l[0].distance_nm(l[1])).sum();
    let straight_nm = w.scenario.from().distance_nm(w.scenario.to());
    assert!((env.to_go_nm() - route_nm).abs() < 1e-9 && route_nm > straight_nm + 20.0);
    let outcome = follow_slots(&mut env);
    assert_eq!(
        outcome,
        seaway_sim::env::Outcome::Arrival,
        "track end {:?}",
        env.metrics.track.last()
    );
    // In `relative` mode the same steering runs aground.
    let mut s = w.scenario.clone();
    s.observation.destination = DestinationSlots::Relative;
    let mut env = NavEnv::new(World::new(s).unwrap()).unwrap();
    env.reset(0, 500).unwrap();
    assert!((env.to_go_nm() - straight_nm).abs() < 1e-9);
    let outcome = follow_slots(&mut env);
    assert_eq!(outcome, seaway_sim::env::Outcome::Grounding);
}

/// Diffusion-model tracks join the traffic: with no other traffic, about `generated_vessels`
/// of them are present at each step of the episode, placed at times that depend on the seed
/// (the same seed, the same traffic).
#[test]
fn generated_tracks_are_placed_in_time_with_the_asked_density() {
    let dir = std::env::temp_dir().join(format!("seaway-gen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("generated.parquet");
    // Twenty 3-hour tracks at 10-minute points sailing east at 12 kn, at t = 0.
    let tracks: Vec<Track> = (0..20)
        .map(|i| Track {
            track_id: i,
            mmsi: 990_000_000 + i as u32,
            vessel: VesselStatic::default(),
            points: (0..19)
                .map(|k| TrackPoint {
                    time_ms: k * 600_000,
                    lat_deg: 4.0 + 0.1 * i as f64,
                    lon_deg: 80.0 + 0.033 * k as f64,
                    sog_kn: 12.0,
                    cog_deg: 90.0,
                    heading_deg: None,
                })
                .collect(),
        })
        .collect();
    seaway_ais::tracks::write_tracks(&path, &tracks, &Default::default()).unwrap();
    let mut s = Scenario::named("case1").unwrap();
    s.traffic.source = seaway_sim::scenario::TrafficSource::None;
    s.traffic.generated_path = Some(path.display().to_string());
    s.traffic.generated_vessels = 40;
    s.traffic.seed_pool = 4;
    let w = World::new(s.clone()).unwrap();
    let counts = |seed: u64| -> Vec<usize> {
        let t = w.traffic(seed).unwrap();
        (0..w.max_steps).map(|k| t.frame(k).ships.len()).collect()
    };
    let c0 = counts(0);
    let mean = c0.iter().sum::<usize>() as f64 / c0.len() as f64;
    assert!(
        (28.0..52.0).contains(&mean),
        "mean {mean} present, asked 40"
    );
    assert!(c0.iter().all(|&c| c > 10), "a step with almost no traffic");
    assert_eq!(counts(0), counts(4), "seeds 0 and 4 share a realisation");
    assert_ne!(c0, counts(1), "seed 1 places the tracks elsewhere in time");
    // Asking for generated vessels without a file is refused, naming the field.
    s.traffic.generated_path = None;
    let e = s.validate("t.toml").unwrap_err().to_string();
    assert!(e.contains("traffic.generated_path"), "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// A fuel "model" that answers the distance it is given as its rate: the environment's fuel over
/// a voyage is then Σ distance fed × step hours.
struct DistanceEcho(f64);

impl seaway_fuel::models::FuelModel for DistanceEcho {
    fn predict_one(&self, x: &seaway_fuel::features::FuelInput) -> f64 {
        x.distance_nm
    }
    fn record_interval_h(&self) -> f64 {
        self.0
    }
}

/// Fuel (t) and distance (nm) of 30 steps at a steady speed through water, no turning.
fn steady(fuel: Box<dyn seaway_fuel::models::FuelModel>, stw_kn: f64) -> (f64, f64) {
    let mut s = Scenario::named("case1").unwrap();
    s.traffic.vessels = 1;
    s.traffic.seed_pool = 1;
    let mut env = NavEnv::new(World::with_fuel(s, fuel).unwrap()).unwrap();
    let m = seaway_sim::policy::sail_steady(&mut env, stw_kn, 0, 0, 30).unwrap();
    assert_eq!(m.steps, 30, "the 30 steps end no episode");
    (m.afc, m.distance_nm)
}

#[test]
fn the_fuel_model_sees_the_distance_over_its_records_interval() {
    // Hourly records: the distance fed is the hour's at the step's pace, so the echoed fuel
    // equals the distance sailed; noon reports (24 h) see 24 times that.
    for interval_h in [1.0, 24.0] {
        let (afc, dist) = steady(Box::new(DistanceEcho(interval_h)), 12.0);
        assert!(dist > 50.0, "{dist}");
        assert!(
            (afc - interval_h * dist).abs() < 1e-9 * afc,
            "interval {interval_h} h: fuel {afc} against distance {dist}"
        );
    }
}

#[test]
fn a_trained_gbdt_burns_more_per_hour_at_higher_speed() {
    let recs = seaway_fuel::synth::generate_fleet(&seaway_fuel::synth::FleetConfig {
        vessels: 120,
        days: 30.0,
        seed: 0,
        ..Default::default()
    });
    let enc = seaway_fuel::FeatureEncoder::new(seaway_fuel::FeatureMode::Paper);
    let (x, y) = (
        enc.encode_records(&recs),
        recs.iter().map(|r| r.fcr_mt_per_h).collect::<Vec<_>>(),
    );
    let p = seaway_fuel::models::ModelParams {
        trees: 300,
        depth: 6,
        ..Default::default()
    };
    let m = seaway_fuel::models::TrainedModel::fit(
        seaway_fuel::models::ModelKind::Gbdt,
        enc,
        &p,
        &x,
        &y,
        None,
    )
    .unwrap()
    .with_record_interval_h(seaway_fuel::records::record_interval_h(&recs).unwrap());
    let m = std::sync::Arc::new(m);
    // Per hour sailed, 14 kn must cost clearly more than 10 kn: this model gives 1.42×. Fed the
    // 10-minute step's own distance, as the environment once did, it answered 1.15× (the rows
    // looked like a ship barely moving, whatever its SOG), and the agents learned that speed
    // was nearly free.
    let rate = |v: f64| {
        let (afc, _) = steady(Box::new(SharedModel(m.clone())), v);
        afc / (30.0 / 6.0)
    };
    let (slow, fast) = (rate(10.0), rate(14.0));
    assert!(
        fast > 1.3 * slow,
        "{slow} t/h at 10 kn, {fast} t/h at 14 kn"
    );
}

struct SharedModel(std::sync::Arc<seaway_fuel::models::TrainedModel>);

impl seaway_fuel::models::FuelModel for SharedModel {
    fn predict_one(&self, x: &seaway_fuel::features::FuelInput) -> f64 {
        self.0.predict_one(x)
    }
    fn record_interval_h(&self) -> f64 {
        self.0.record_interval_h()
    }
}

/// `seaway eval --gamma`: the discounted return is Σ γ^t r_t of the step rewards, restarts at
/// each reset, and changes nothing else (an episode without it serialises as before).
#[test]
fn the_discounted_return_is_the_discounted_sum_of_the_step_rewards() {
    let w = world("case1", 120);
    let play = |env: &mut NavEnv, seed: u64| {
        Env::reset(env, seed, ResetOptions { episode: 3 }).unwrap();
        let mut rewards = Vec::new();
        for k in 0..400 {
            let a = [((k % 9) as f32 - 4.0) * 5.0, 8.0 + (k % 5) as f32];
            let t = Env::step(env, &a).unwrap();
            rewards.push(t.reward);
            if t.done() {
                break;
            }
        }
        (rewards, env.metrics.clone())
    };
    let mut plain = NavEnv::new(w.clone()).unwrap();
    let (r0, m0) = play(&mut plain, 2);
    assert_eq!(m0.discounted_ar, None);
    let json = serde_json::to_value(&m0).unwrap();
    assert!(json.get("discounted_ar").is_none(), "{json}");

    let g = 0.97;
    let mut env = NavEnv::new(w).unwrap();
    env.set_discount(Some(g));
    for seed in [2, 3] {
        let (r, m) = play(&mut env, seed);
        assert!(r.len() > 10, "a real episode");
        let want: f64 = r
            .iter()
            .enumerate()
            .map(|(t, x)| g.powi(t as i32) * x)
            .sum();
        let got = m.discounted_ar.expect("played with a discount");
        assert!(
            (got - want).abs() < 1e-9 * want.abs().max(1.0),
            "{got} vs {want}"
        );
        let ar: f64 = r.iter().sum();
        assert!((m.ar - ar).abs() < 1e-9 * ar.abs().max(1.0));
        if seed == 2 {
            assert_eq!(
                r.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                r0.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                "same rewards as without"
            );
            assert_eq!(m.ar.to_bits(), m0.ar.to_bits());
        }
    }
}
