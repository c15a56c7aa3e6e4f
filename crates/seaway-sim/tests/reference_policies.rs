//! The reference policies on the three cases: straight arrives in cases 1 and 3 and grounds in
//! case 2; the route planner arrives in all three before the deadline.

use seaway_sim::env::{NavEnv, Outcome, World};
use seaway_sim::policy::{run_episode, Planner, Straight};
use seaway_sim::scenario::Scenario;

fn run(case: &str, planner: bool) -> seaway_sim::env::EpisodeMetrics {
    let mut s = Scenario::named(case).unwrap();
    s.traffic.vessels = 60; // lighter traffic keeps the test quick; the route is what is judged
    let world = World::new(s).unwrap();
    let mut env = NavEnv::new(world).unwrap();
    if planner {
        run_episode(&mut env, &mut Planner::default(), 1, 10_000).unwrap()
    } else {
        run_episode(&mut env, &mut Straight, 1, 10_000).unwrap()
    }
}

#[test]
fn straight_line_arrives_in_cases_1_and_3_and_grounds_in_case_2() {
    for case in ["case1", "case3"] {
        let m = run(case, false);
        assert_eq!(
            m.outcome,
            Outcome::Arrival,
            "{case}: {:?} after {} steps",
            m.outcome,
            m.steps
        );
    }
    assert_eq!(run("case2", false).outcome, Outcome::Grounding);
}

#[test]
fn planner_arrives_everywhere_before_the_deadline() {
    for case in ["case1", "case2", "case3"] {
        let m = run(case, true);
        assert_eq!(m.outcome, Outcome::Arrival, "{case}: {:?}", m.outcome);
        let late = m.arrival_vs_deadline_min.unwrap();
        assert!(late <= 0.0, "{case}: {late} min late");
    }
}
