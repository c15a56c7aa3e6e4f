//! The least-fuel optimiser against analytical solutions (Zermelo's navigation problem, slow
//! steaming in still water), against land, and against the environment that sails its plans.

use seaway_core::geo::{LatLon, MS_PER_KN};
use seaway_core::land::Land;
use seaway_core::time::UnixMs;
use seaway_fuel::features::FuelInput;
use seaway_fuel::models::FuelModel;
use seaway_sim::currents::{Current, CurrentField, NoCurrent};
use seaway_sim::env::{NavEnv, World};
use seaway_sim::optimal::{plan_voyage, Objective, PlanError, PlanOptions, VoyagePlan};
use seaway_sim::policy::{run_episode, Optimal, Policy};
use seaway_sim::scenario::Scenario;
use std::sync::Arc;

/// Open water on the equator, far from the embedded land: the plane of the analytical cases.
fn open_sea(to: [f64; 2], window_h: f64, step_min: f64, stw: (f64, f64)) -> Scenario {
    let text = format!(
        r#"
name = "zermelo"
[region]
lat_min = -2.0
lat_max = 2.0
lon_min = 60.0
lon_max = 66.0
[time]
start = "2024-02-08T00:00:00Z"
window_h = {window_h}
step_min = {step_min}
[route]
from = [0.0, 61.0]
to = [{}, {}]
[own_ship]
stw_min_kn = {}
stw_max_kn = {}
max_turn_deg = 90.0
[traffic]
source = "none"
[currents]
source = "none"
[curriculum]
omega0_nm = 0.05
omega_final_nm = 0.05
"#,
        to[0], to[1], stw.0, stw.1
    );
    Scenario::from_toml(&text, "zermelo.toml").expect("a valid scenario")
}

/// North of the start, nm.
fn y_nm(p: LatLon) -> f64 {
    p.lat_deg * 60.0
}

struct Uniform(Current);
impl CurrentField for Uniform {
    fn current(&self, _: LatLon, _: UnixMs) -> Current {
        self.0
    }
}

/// Eastward current growing linearly northward: u = k·y (kn, y in nm).
struct Shear {
    k_per_h: f64,
}
impl CurrentField for Shear {
    fn current(&self, p: LatLon, _: UnixMs) -> Current {
        Current {
            u_ms: self.k_per_h * y_nm(p) * MS_PER_KN,
            v_ms: 0.0,
        }
    }
}

/// An eastward band of current between two longitudes that flows west (against an eastbound
/// ship) until `flip_ms` and east after it.
struct ReversingBand {
    lon: (f64, f64),
    kn: f64,
    flip_ms: UnixMs,
}
impl CurrentField for ReversingBand {
    fn current(&self, p: LatLon, t: UnixMs) -> Current {
        if p.lon_deg < self.lon.0 || p.lon_deg > self.lon.1 {
            return Current::default();
        }
        let s = if t < self.flip_ms { -1.0 } else { 1.0 };
        Current {
            u_ms: s * self.kn * MS_PER_KN,
            v_ms: 0.0,
        }
    }
}

/// Fuel rate a·STW³, t/h.
struct Cubic(f64);
impl FuelModel for Cubic {
    fn predict_one(&self, x: &FuelInput) -> f64 {
        self.0 * x.stw_kn.powi(3)
    }
}

fn world(s: Scenario, c: impl CurrentField + 'static, fuel: f64) -> Arc<World> {
    World::with_parts(s, Box::new(c), Box::new(Cubic(fuel))).expect("a world")
}

fn least_time() -> PlanOptions {
    PlanOptions {
        objective: Objective::Time,
        resolution_nm: 2.0,
        ..PlanOptions::default()
    }
}

/// The plan's steady heading: the median of its steps' headings after the first turn.
fn median_heading(p: &VoyagePlan) -> f64 {
    let mut h: Vec<f64> = p.steps[2..].iter().map(|s| s.heading_deg).collect();
    h.sort_by(f64::total_cmp);
    h[h.len() / 2]
}

#[test]
fn in_a_uniform_current_the_least_time_heading_and_time_are_zermelos() {
    let scn = open_sea([0.5, 62.5], 14.0, 1.0, (2.0, 10.0));
    let (from, to) = (scn.from(), scn.to());
    let cur = Current {
        u_ms: 1.0 * MS_PER_KN,
        v_ms: 2.0 * MS_PER_KN,
    };
    let w = world(scn, Uniform(cur), 0.01);
    let p = plan_voyage(&w, &least_time()).expect("a plan");
    // Closed form: the course over ground is the straight line; the heading cancels the
    // cross-track current and the along-track part adds to the speed made good.
    let b = from.bearing_deg(to).to_radians();
    let (u, v, stw) = (1.0, 2.0, 10.0);
    let along = u * b.sin() + v * b.cos();
    let cross = u * b.cos() - v * b.sin();
    let heading = b.to_degrees() - (cross / stw).asin().to_degrees();
    let sog = along + (stw * stw - cross * cross).sqrt();
    let t_h = (from.distance_nm(to) - 0.05) / sog;
    let got_h = median_heading(&p);
    println!(
        "uniform current: heading {got_h:.4}° vs {heading:.4}°, time {:.5} h vs {t_h:.5} h",
        p.reach_h
    );
    assert!(
        ((got_h - heading) / heading).abs() < 0.005,
        "heading {got_h} vs {heading}"
    );
    assert!(
        ((p.reach_h - t_h) / t_h).abs() < 0.005,
        "time {} h vs {t_h} h",
        p.reach_h
    );
}

#[test]
fn in_a_linear_shear_current_the_least_time_is_zermelos() {
    // u = k·y: the optimal track bows into the favourable current. With the heading θ0 at the
    // start (from the x axis), X = (V/k)·(ln(sec θ0 + tan θ0) + sec θ0 tan θ0) and
    // T = 2 tan θ0 / k (Zermelo's first integral V / cos θ + k y = const, integrated).
    let (stw, k) = (10.0, 0.2);
    let scn = open_sea([0.0, 61.0 + 100.0 / 60.0], 14.0, 1.0, (2.0, stw));
    let x_nm = scn.from().distance_nm(scn.to()) - 0.05;
    let w = world(scn, Shear { k_per_h: k }, 0.01);
    let p = plan_voyage(&w, &least_time()).expect("a plan");
    let x_of = |th: f64| {
        let (s, t) = (1.0 / th.cos(), th.tan());
        stw / k * ((s + t).ln() + s * t)
    };
    let (mut lo, mut hi) = (0.0, 1.5);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if x_of(mid) < x_nm {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t_h = 2.0 * lo.tan() / k;
    let straight_h = x_nm / stw;
    assert!(t_h < 0.92 * straight_h, "the case must reward bowing");
    println!(
        "linear shear: least time {:.5} h vs Zermelo's {t_h:.5} h (straight {straight_h:.5} h)",
        p.reach_h
    );
    assert!(
        ((p.reach_h - t_h) / t_h).abs() < 0.01,
        "least time {} h vs Zermelo's {t_h} h (straight: {straight_h} h)",
        p.reach_h
    );
    // It bows north, into the favourable current, by about Zermelo's apex.
    let apex = p
        .steps
        .iter()
        .map(|s| y_nm(LatLon::new(s.lat_deg, s.lon_deg)))
        .fold(0.0, f64::max);
    let apex_want = stw * (1.0 / lo.cos() - 1.0) / k;
    assert!(
        (apex - apex_want).abs() < 0.15 * apex_want,
        "apex {apex} nm vs {apex_want} nm"
    );
}

#[test]
fn in_still_water_with_a_cubic_law_the_plan_sails_at_constant_speed_to_the_deadline() {
    let (a, window_h) = (0.01, 20.0);
    let scn = open_sea([0.0, 61.0 + 200.0 / 60.0], window_h, 10.0, (6.0, 15.0));
    let d_nm = scn.from().distance_nm(scn.to()) - 0.05;
    let w = world(scn, NoCurrent, a);
    let opts = PlanOptions::default();
    let p = plan_voyage(&w, &opts).expect("a plan");
    let t_h = window_h - opts.margin_s / 3600.0;
    // Closed form: a·v³·T with v = D / T.
    let want = a * d_nm.powi(3) / (t_h * t_h);
    println!(
        "still water, cubic law: fuel {:.5} t vs {want:.5} t",
        p.fuel_t
    );
    assert!(
        ((p.fuel_t - want) / want).abs() < 0.005,
        "fuel {} t vs {want} t",
        p.fuel_t
    );
    let (lo, hi) = p.steps.iter().fold((f64::INFINITY, 0.0f64), |(l, h), s| {
        (l.min(s.stw_kn), h.max(s.stw_kn))
    });
    assert!(hi - lo < 0.05, "speeds {lo}..{hi} kn");
    assert!(p.arrival_vs_deadline_min <= 0.0 && p.arrival_vs_deadline_min > -10.0);
    // Arriving early would cost more: the same track at a speed 5 % higher.
    let faster = a * (1.05 * d_nm / t_h).powi(3) * (t_h / 1.05);
    assert!(p.fuel_t < faster);
}

#[test]
fn the_environment_charges_exactly_the_plans_fuel() {
    let scn = Scenario::named("case1").expect("case1").held_out_traffic();
    let w = World::new(scn).expect("world");
    let mut pol = Optimal::plan(&w, &PlanOptions::default()).expect("a plan");
    let planned = pol.plan.clone();
    let mut env = NavEnv::new(w.clone()).expect("env");
    let m = run_episode(
        &mut env,
        &mut pol,
        1_000_000,
        w.scenario.curriculum.episodes,
    )
    .expect("an episode");
    assert!(m.arrived, "{:?}", m.outcome);
    assert_eq!(
        m.afc, planned.fuel_t,
        "the environment's AFC is the plan's fuel"
    );
    assert_eq!(m.steps, planned.steps.len());
    assert_eq!(
        m.arrival_vs_deadline_min,
        Some(planned.arrival_vs_deadline_min)
    );
    assert!(planned.arrival_vs_deadline_min <= 0.0);
    // A second episode with the same policy sails the same voyage.
    pol.start(&env);
    let m2 = run_episode(
        &mut env,
        &mut pol,
        1_000_001,
        w.scenario.curriculum.episodes,
    )
    .expect("an episode");
    assert_eq!(m2.afc, m.afc);
}

/// Does the segment a–b cross any edge of the land's rings (in the lon/lat plane)?
fn crosses_land(land: &Land, a: LatLon, b: LatLon) -> bool {
    let (ax, ay, bx, by) = (a.lon_deg, a.lat_deg, b.lon_deg, b.lat_deg);
    let orient = |px: f64, py: f64, qx: f64, qy: f64, rx: f64, ry: f64| {
        (qx - px) * (ry - py) - (qy - py) * (rx - px)
    };
    land.rings().iter().any(|r| {
        r.points
            .iter()
            .zip(r.points.iter().cycle().skip(1))
            .any(|(p, q)| {
                let d1 = orient(ax, ay, bx, by, p[0], p[1]);
                let d2 = orient(ax, ay, bx, by, q[0], q[1]);
                let d3 = orient(p[0], p[1], q[0], q[1], ax, ay);
                let d4 = orient(p[0], p[1], q[0], q[1], bx, by);
                d1 * d2 < 0.0 && d3 * d4 < 0.0
            })
    }) || land.contains(a)
        || land.contains(b)
}

#[test]
fn a_plan_never_crosses_land() {
    let land = Land::embedded();
    for case in ["case1", "case2", "case3"] {
        let w = World::new(Scenario::named(case).expect("case")).expect("world");
        let p = plan_voyage(&w, &PlanOptions::default()).expect("a plan");
        let mut prev = w.scenario.from();
        for s in &p.steps {
            let here = LatLon::new(s.lat_deg, s.lon_deg);
            assert!(
                !crosses_land(land, prev, here),
                "{case}: step {} from {prev:?} to {here:?} crosses land",
                s.step
            );
            prev = here;
        }
        let wp: Vec<LatLon> = p
            .waypoints
            .iter()
            .map(|w| LatLon::new(w.lat_deg, w.lon_deg))
            .collect();
        for l in wp.windows(2) {
            assert!(
                !crosses_land(land, l[0], l[1]),
                "{case}: leg {l:?} crosses land"
            );
        }
        assert!(p.arrival_vs_deadline_min <= 0.0, "{case} arrives late");
    }
}

#[test]
fn the_plans_timing_uses_a_current_that_reverses_halfway() {
    // 200 nm east in 20 h; between 80 and 140 nm from the start a 3-kn current runs west for
    // the first 10 h and east after. A plan that knows it reaches the band as it turns.
    let window_h = 20.0;
    let scn = open_sea([0.0, 61.0 + 200.0 / 60.0], window_h, 10.0, (6.0, 15.0));
    let flip_ms = scn.start_ms() + (window_h / 2.0 * 3.6e6) as i64;
    let band = ReversingBand {
        lon: (61.0 + 80.0 / 60.0, 61.0 + 140.0 / 60.0),
        kn: 3.0,
        flip_ms,
    };
    let true_world = world(scn.clone(), band, 0.01);
    // Averaged over the window the band is still water.
    let avg_world = world(scn, NoCurrent, 0.01);
    let opts = PlanOptions::default();
    let timed = plan_voyage(&true_world, &opts).expect("a plan");
    let averaged = plan_voyage(&avg_world, &opts).expect("a plan");
    // The averaged plan sails at one speed; sailed in the true current and re-timed to arrive
    // by the deadline (its one speed solved again), it burns more than the plan that knew.
    let spread = averaged
        .stw_schedule_kn
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
    assert!(spread.1 - spread.0 < 0.05, "{spread:?}");
    let retimed = plan_voyage(
        &true_world,
        &PlanOptions {
            fixed_track: Some(
                averaged
                    .waypoints
                    .iter()
                    .map(|w| LatLon::new(w.lat_deg, w.lon_deg))
                    .collect(),
            ),
            speed_blocks: 1,
            ..opts.clone()
        },
    )
    .expect("a plan");
    assert!(timed.arrival_vs_deadline_min <= 0.0);
    println!(
        "reversing band: {:.3} t timed vs {:.3} t planned on the averaged current and re-timed",
        timed.fuel_t, retimed.fuel_t
    );
    assert!(
        timed.fuel_t < 0.97 * retimed.fuel_t,
        "timed {} t vs averaged-and-retimed {} t",
        timed.fuel_t,
        retimed.fuel_t
    );
    // It is in the band mostly after the turn.
    let in_band_before: usize = timed
        .steps
        .iter()
        .filter(|s| {
            s.lon_deg > 61.0 + 80.0 / 60.0
                && s.lon_deg < 61.0 + 140.0 / 60.0
                && seaway_core::time::parse_utc_ms(&s.time).unwrap() <= flip_ms
        })
        .count();
    assert!(
        in_band_before <= 6,
        "{in_band_before} steps in the band before the turn"
    );
}

#[test]
fn an_unreachable_deadline_is_an_error_that_says_the_fastest_time() {
    let mut scn = Scenario::named("case1").expect("case1");
    scn.time.window_h = 10.0;
    let w = World::new(scn).expect("world");
    match plan_voyage(&w, &PlanOptions::default()) {
        Err(PlanError::Deadline {
            fastest_h,
            window_h,
            ..
        }) => {
            assert!(fastest_h > 14.0 && fastest_h < 17.0, "{fastest_h}");
            assert_eq!(window_h, 10.0);
        }
        other => panic!(
            "expected a deadline error, got {:?}",
            other.map(|p| p.fuel_t)
        ),
    }
}

#[test]
fn the_plan_keeps_the_cheaper_of_the_searched_and_the_planners_track() {
    use seaway_sim::optimal::TrackSource;
    use seaway_sim::route::plan_route;
    let w = World::new(Scenario::named("case1").expect("case1")).expect("world");
    let both = plan_voyage(&w, &PlanOptions::default()).expect("a plan");
    let searched = plan_voyage(
        &w,
        &PlanOptions {
            try_planner_track: false,
            ..PlanOptions::default()
        },
    )
    .expect("a searched plan");
    let route = plan_route(&w.scenario, &w.mask, 0.05, 1).expect("the planner's route");
    let along = plan_voyage(
        &w,
        &PlanOptions {
            fixed_track: Some(route.clone()),
            ..PlanOptions::default()
        },
    )
    .expect("a plan along the planner's route");
    assert_eq!(searched.track, TrackSource::Search);
    assert_eq!(along.track, TrackSource::Given);
    let (best, _) = if along.fuel_t < searched.fuel_t {
        (&along, &searched)
    } else {
        (&searched, &along)
    };
    assert_eq!(both.fuel_t, best.fuel_t, "the cheaper of the two");
    assert_eq!(both.candidates.searched, Some(searched.fuel_t));
    assert_eq!(both.candidates.planner_track, Some(along.fuel_t));
    assert_eq!(both.waypoints, best.waypoints);
    if best.track == TrackSource::Given {
        assert_eq!(both.track, TrackSource::Planner);
        let track_of = |p: &VoyagePlan| {
            p.waypoints
                .iter()
                .map(|w| LatLon::new(w.lat_deg, w.lon_deg))
                .collect::<Vec<_>>()
        };
        assert_eq!(track_of(&both), route);
    } else {
        assert_eq!(both.track, TrackSource::Search);
    }
}

#[test]
fn the_planners_voyage_is_a_candidate_sailed_as_the_planner_sails_it() {
    use seaway_sim::optimal::sail::{sail, Follower};
    use seaway_sim::policy::Planner;
    use seaway_sim::route::plan_route;
    for case in ["case1", "case3"] {
        let w = World::new(Scenario::named(case).expect("case").held_out_traffic()).expect("world");
        let mut env = NavEnv::new(w.clone()).expect("env");
        let episode = w.scenario.curriculum.episodes;
        let m = run_episode(&mut env, &mut Planner::default(), 1_000_000, episode).expect("run");
        assert!(m.arrived, "{case}: {:?}", m.outcome);
        let route = plan_route(&w.scenario, &w.mask, 0.05, 1).expect("a route");
        let mut law = Follower::planner_law(route);
        let sailed = sail(&w, &mut law, false);
        assert_eq!(
            sailed.fuel_t, m.afc,
            "{case}: the planner's fuel, to the bit"
        );
        assert_eq!(sailed.arrival_step, Some(m.steps), "{case}");
        // The plan is never dearer than that voyage, and says what it tried.
        let p = plan_voyage(&w, &PlanOptions::default()).expect("a plan");
        assert_eq!(p.candidates.planner_voyage, Some(m.afc), "{case}");
        assert!(
            p.fuel_t <= m.afc,
            "{case}: {} t against the planner's {} t",
            p.fuel_t,
            m.afc
        );
        // Sailed in the environment, the plan costs what it said, whichever voyage it chose.
        let mut pol = Optimal::from_plan(p.clone());
        let mo = run_episode(&mut env, &mut pol, 1_000_000, episode).expect("run");
        assert_eq!(mo.afc, p.fuel_t, "{case}");
    }
}
