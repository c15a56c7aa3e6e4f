//! The safety filter (`action.shield_margin`): it gives way to a vessel on a collision course,
//! to starboard, keeps a command for the coast off it, leaves a clear sea's voyage to the bit,
//! and refuses bad margins by name.

use seaway_core::track::{Track, TrackPoint, VesselStatic};
use seaway_sim::env::{initial_state, Action, NavEnv, Outcome, World};
use seaway_sim::scenario::{Scenario, TrafficSource};

/// Case 1 with one vessel, from a Parquet file in `dir`, that starts `ahead_nm` ahead of the own
/// ship on its first leg and sails the reciprocal course at 12 kn.
fn head_on(dir: &std::path::Path, ahead_nm: f64) -> Scenario {
    let mut s = Scenario::named("case1").unwrap();
    s.traffic.source = TrafficSource::None;
    let own = initial_state(&s, &World::new(s.clone()).unwrap().route);
    let course = own.heading_deg;
    let start = own.pos.destination(course, ahead_nm);
    let back = (course + 180.0) % 360.0;
    let t0 = s.start_ms();
    let track = Track {
        track_id: 1,
        mmsi: 990_000_001,
        vessel: VesselStatic {
            length_m: Some(180.0),
            beam_m: Some(28.0),
            ..Default::default()
        },
        points: (0..19)
            .map(|k| {
                let p = start.destination(back, 2.0 * k as f64);
                TrackPoint {
                    time_ms: t0 + k * 600_000,
                    lat_deg: p.lat_deg,
                    lon_deg: p.lon_deg,
                    sog_kn: 12.0,
                    cog_deg: back,
                    heading_deg: None,
                }
            })
            .collect(),
    };
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join("head_on.parquet");
    seaway_ais::tracks::write_tracks(&path, &[track], &Default::default()).unwrap();
    s.traffic.source = TrafficSource::Tracks;
    s.traffic.path = Some(path.display().to_string());
    s
}

/// Sails `steps` steps straight on at 12 kn; the metrics and the heading after each step.
fn straight_on(s: Scenario, steps: usize) -> (seaway_sim::env::EpisodeMetrics, Vec<f64>) {
    let mut env = NavEnv::new(World::new(s).unwrap()).unwrap();
    env.reset(0, 10_000).unwrap();
    let mut headings = Vec::new();
    for _ in 0..steps {
        let st = env.step(Action {
            dpsi_deg: 0.0,
            stw_kn: 12.0,
        });
        headings.push(env.state.heading_deg);
        if st.terminated || st.truncated {
            break;
        }
    }
    (env.metrics.clone(), headings)
}

#[test]
fn the_filter_gives_way_to_starboard_to_a_vessel_head_on() {
    let dir = std::env::temp_dir().join(format!("seaway-shield-{}", std::process::id()));
    // 8 nm apart, closing at 24 kn: they meet at the end of the second step (the current sets
    // the own ship a little aside).
    let s = head_on(&dir, 8.0);
    let course0 = initial_state(&s, &World::new(s.clone()).unwrap().route).heading_deg;
    let (blind, _) = straight_on(s.clone(), 4);
    let blind_closest = blind.min_cpa_nm.expect("the vessel was in view");
    assert!(
        blind_closest < 0.5,
        "the blind ship passed {blind_closest} nm off"
    );
    assert_eq!(blind.shield_steps, 0);

    let mut guarded = s;
    guarded.action.shield_margin = 1.0;
    let (m, headings) = straight_on(guarded, 4);
    assert!(m.shield_steps >= 1, "the filter never acted");
    // It sees the vessel after the first step (inside the 10-nm window), and turns then.
    let turned = headings
        .iter()
        .map(|&h| seaway_core::geo::angle_diff_deg(course0, h))
        .find(|d| d.abs() > 1e-9)
        .expect("it never turned");
    assert!(turned > 0.0, "it turned {turned}° (to port)");
    let closest = m.min_cpa_nm.expect("the vessel was in view");
    assert!(closest > 0.5, "closest approach {closest} nm");
    assert_ne!(m.outcome, Outcome::Collision);
    assert!(
        m.close_quarters.values().sum::<u32>() <= blind.close_quarters.values().sum::<u32>(),
        "{:?} against {:?}",
        m.close_quarters,
        blind.close_quarters
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn with_nothing_in_view_the_filter_leaves_the_voyage_to_the_bit() {
    let mut s = Scenario::named("case1").unwrap();
    s.traffic.source = TrafficSource::None;
    let (plain, _) = straight_on(s.clone(), 30);
    s.action.shield_margin = 2.0;
    let (guarded, _) = straight_on(s, 30);
    assert_eq!(plain, guarded);
}

#[test]
fn a_bad_margin_is_refused_by_name() {
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let mut s = Scenario::named("case1").unwrap();
        s.action.shield_margin = bad;
        let e = s.validate("t.toml").unwrap_err().to_string();
        assert!(e.contains("action.shield_margin"), "{e}");
    }
}

/// Steers every step for Galle, on Sri Lanka's south-west coast, at 12 kn through an empty
/// sea: the metrics after at most `steps` steps.
fn for_the_coast(s: Scenario, steps: usize) -> seaway_sim::env::EpisodeMetrics {
    let galle = seaway_core::geo::LatLon::new(6.03, 80.22);
    let mut env = NavEnv::new(World::new(s).unwrap()).unwrap();
    env.reset(0, 10_000).unwrap();
    for _ in 0..steps {
        let to = env.state.pos.bearing_deg(galle);
        let st = env.step(Action {
            dpsi_deg: seaway_core::geo::angle_diff_deg(env.state.heading_deg, to),
            stw_kn: 12.0,
        });
        if st.terminated || st.truncated {
            break;
        }
    }
    env.metrics.clone()
}

#[test]
fn the_filter_keeps_a_command_for_the_coast_off_it() {
    let mut s = Scenario::named("case1").unwrap();
    s.traffic.source = TrafficSource::None;
    let blind = for_the_coast(s.clone(), 80);
    assert_eq!(
        blind.outcome,
        Outcome::Grounding,
        "the test should reach land"
    );
    s.action.shield_margin = 1.0;
    let guarded = for_the_coast(s, 80);
    assert_ne!(guarded.outcome, Outcome::Grounding);
    assert!(guarded.shield_steps >= 1, "the filter never acted");
    // It sailed on along the coast rather than stopping short of it.
    assert!(
        guarded.steps >= blind.steps,
        "{} < {}",
        guarded.steps,
        blind.steps
    );
}
