//! seaway's own claims for its navigator, `pilot` (beyond the paper), judged per case against
//! the two reference voyages it must beat: the land-avoiding `planner` at the deadline's speed
//! and the least-fuel plan `optimal`, both sailed blind through the same held-out traffic.
//!
//! Each claim has the values that decide it and, where both sides are means over episodes,
//! whether the gap exceeds their combined standard error (`clear`), so that the report itself
//! says whether a claim holds and how firmly.

use crate::paper::run_value;
use serde_json::{json, Value};

/// The method the claims are about.
pub const NAVIGATOR: &str = "pilot";

/// An arrival more than this many minutes before the deadline is too early (fuel spent on
/// haste).
const EARLIEST_MIN: f64 = -60.0;

/// The least share of evaluation episodes that must arrive (14 of 15).
const ARRIVAL_SHARE: f64 = 14.0 / 15.0;

/// The fuel of the arrivals may exceed the least-fuel plan's by this much, per cent.
const OPTIMAL_SLACK_PCT: f64 = 5.0;

fn combined(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.hypot(y)),
        (Some(x), None) | (None, Some(x)) => Some(x),
        (None, None) => None,
    }
}

fn show(m: f64, se: Option<f64>, p: usize) -> String {
    match se {
        Some(s) => format!("{m:.p$} (se {s:.p$})"),
        None => format!("{m:.p$}"),
    }
}

/// One claim: `a` (the navigator's) against `b` on `key`, holding when `a − b` is on the
/// right side of `slack` (`lower`: smaller is better).
struct Compare<'a> {
    id: String,
    claim: String,
    key: &'a str,
    other: &'a str,
    lower: bool,
    /// The claim holds for `a ≤ b + slack` (lower) or `a ≥ b − slack`.
    slack: f64,
    decimals: usize,
}

fn compare(metrics: &Value, case: &str, c: Compare) -> Value {
    let (Some((a, sa)), Some((b, sb))) = (
        run_value(metrics, case, NAVIGATOR, c.key),
        run_value(metrics, case, c.other, c.key),
    ) else {
        return row(&c.id, &c.claim, "not run".into(), None, None);
    };
    let gap = a - b;
    let holds = if c.lower {
        gap <= c.slack
    } else {
        gap >= -c.slack
    };
    let se = combined(sa, sb);
    let margin = if c.lower {
        c.slack - gap
    } else {
        gap + c.slack
    };
    let p = c.decimals;
    row(
        &c.id,
        &c.claim,
        format!(
            "{NAVIGATOR} {}, {} {}",
            show(a, sa, p),
            c.other,
            show(b, sb, p)
        ),
        Some(holds),
        se.map(|s| margin.abs() > s),
    )
}

fn row(id: &str, claim: &str, here: String, holds: Option<bool>, clear: Option<bool>) -> Value {
    json!({"id": id, "claim": claim, "here": here, "holds": holds, "clear": clear})
}

/// The claims for one case (`metrics.json`'s `caseK`).
fn case_claims(metrics: &Value, case: &str) -> Vec<Value> {
    let me = &metrics[case][NAVIGATOR];
    if me.is_null() {
        return Vec::new();
    }
    let mut out = Vec::new();
    // Arrival: at least 14 of 15, none late, none more than an hour early.
    let n = me["episodes"].as_u64().unwrap_or(0);
    let arrived = me["outcomes"]["arrival"].as_u64().unwrap_or(0);
    let window = me["arrival_window_min"]
        .as_array()
        .and_then(|w| Some([w.first()?.as_f64()?, w.get(1)?.as_f64()?]));
    let on_time = window.is_some_and(|[lo, hi]| hi <= 0.0 && lo >= EARLIEST_MIN);
    out.push(row(
        &format!("{case}.arrives_on_time"),
        "arrives in at least 14 of 15 episodes, none after the deadline, none more than 60 min before it",
        format!(
            "{arrived} of {n} arrive{}",
            window.map_or(String::new(), |[lo, hi]| format!(", {lo:+.0} to {hi:+.0} min against the deadline"))
        ),
        Some(n > 0 && arrived as f64 >= ARRIVAL_SHARE * n as f64 - 1e-9 && on_time),
        None,
    ));
    // Fuel of the arrivals.
    out.push(compare(
        metrics,
        case,
        Compare {
            id: format!("{case}.fuel_vs_planner"),
            claim: "burns no more than the planner (mean AFC of arrivals, t)".into(),
            key: "afc_arrived",
            other: "planner",
            lower: true,
            slack: 0.0,
            decimals: 2,
        },
    ));
    let opt = run_value(metrics, case, "optimal", "afc_arrived").map(|v| v.0);
    out.push(compare(
        metrics,
        case,
        Compare {
            id: format!("{case}.fuel_vs_optimal"),
            claim: format!(
                "burns within {OPTIMAL_SLACK_PCT:.0} % of the least-fuel plan (mean AFC of arrivals, t)"
            ),
            key: "afc_arrived",
            other: "optimal",
            lower: true,
            slack: opt.map_or(0.0, |o| o * OPTIMAL_SLACK_PCT / 100.0),
            decimals: 2,
        },
    ));
    // No casualty.
    let count = |k: &str| me["outcomes"][k].as_u64().unwrap_or(0);
    let (col, gro) = (count("collision"), count("grounding"));
    out.push(row(
        &format!("{case}.no_casualty"),
        "no collision and no grounding",
        format!("{col} collisions, {gro} groundings in {n} episodes"),
        Some(n > 0 && col + gro == 0),
        None,
    ));
    // Safety against the blind least-fuel plan in the same traffic.
    out.push(compare(
        metrics,
        case,
        Compare {
            id: format!("{case}.close_quarters_vs_optimal"),
            claim: "meets fewer close-quarters situations than the least-fuel plan (per episode)"
                .into(),
            key: "close_quarters",
            other: "optimal",
            lower: true,
            slack: -1e-12,
            decimals: 2,
        },
    ));
    out.push(compare(
        metrics,
        case,
        Compare {
            id: format!("{case}.closest_approach_vs_optimal"),
            claim: "keeps a closest approach no smaller than the least-fuel plan's (mean, nm)"
                .into(),
            key: "min_cpa_nm",
            other: "optimal",
            lower: false,
            slack: 0.0,
            decimals: 2,
        },
    ));
    // The paper's reward.
    out.push(compare(
        metrics,
        case,
        Compare {
            id: format!("{case}.ar_vs_planner"),
            claim: "earns at least the planner's AR (the paper's reward)".into(),
            key: "ar",
            other: "planner",
            lower: false,
            slack: 0.0,
            decimals: 2,
        },
    ));
    out
}

/// The navigator's claims over every case of `metrics` (a run's metrics.json): the
/// `navigator` key. `claims`, each with `id` (`caseK.…`), `claim`, `here` (the values that
/// decide it), `holds` (`null` where the plan lacks what it needs) and `clear` (the decisive
/// gap exceeds its standard error); `judged` and `hold` count them. Empty when the plan has no
/// `pilot` method.
pub fn claims(metrics: &Value) -> Value {
    let mut cases: Vec<&String> = metrics
        .as_object()
        .map(|o| o.keys().filter(|k| o[*k][NAVIGATOR].is_object()).collect())
        .unwrap_or_default();
    cases.sort();
    let rows: Vec<Value> = cases.iter().flat_map(|c| case_claims(metrics, c)).collect();
    let judged = rows.iter().filter(|r| r["holds"].is_boolean()).count();
    let hold = rows.iter().filter(|r| r["holds"] == true).count();
    json!({"claims": rows, "judged": judged, "hold": hold})
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stat(mean: f64, sd: f64, n: u64) -> Value {
        json!({"mean": mean, "sd": sd, "n": n})
    }

    fn case(pilot_afc: f64, pilot_cq: f64, window: [f64; 2], outcomes: Value) -> Value {
        json!({
            "pilot": {
                "afc_arrived": stat(pilot_afc, 0.1, 15), "ar": stat(330.0, 1.0, 15),
                "close_quarters": stat(pilot_cq, 1.0, 15), "min_cpa_nm": stat(0.8, 0.3, 15),
                "episodes": 15, "outcomes": outcomes, "arrival_window_min": window,
            },
            "planner": {
                "afc_arrived": stat(22.25, 0.0, 5), "ar": stat(328.0, 1.0, 5),
                "close_quarters": stat(4.4, 1.7, 5), "min_cpa_nm": stat(0.55, 0.2, 5),
            },
            "optimal": {
                "afc_arrived": stat(21.59, 0.0, 5), "ar": stat(328.0, 1.0, 5),
                "close_quarters": stat(3.2, 1.9, 5), "min_cpa_nm": stat(0.33, 0.08, 5),
            },
        })
    }

    fn holds(v: &Value, id: &str) -> Value {
        v["claims"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["id"] == id)
            .unwrap_or_else(|| panic!("no claim {id}"))["holds"]
            .clone()
    }

    #[test]
    fn every_claim_holds_for_a_navigator_that_does_what_it_should() {
        let m = json!({"case1": case(22.0, 1.0, [-20.0, -10.0], json!({"arrival": 15}))});
        let v = claims(&m);
        assert_eq!(v["judged"], 7);
        assert_eq!(v["hold"], 7, "{v:#}");
    }

    #[test]
    fn each_failure_is_caught() {
        // Dearer than the planner (and than optimal + 5 %), more close quarters, one late, one
        // collision.
        let m = json!({"case2": case(23.0, 4.0, [-30.0, 10.0], json!({"arrival": 14, "collision": 1}))});
        let v = claims(&m);
        for id in [
            "case2.fuel_vs_planner",
            "case2.fuel_vs_optimal",
            "case2.close_quarters_vs_optimal",
            "case2.no_casualty",
            "case2.arrives_on_time",
        ] {
            assert_eq!(holds(&v, id), false, "{id}: {v:#}");
        }
        assert_eq!(holds(&v, "case2.ar_vs_planner"), true);
        // Two hours early fails the arrival claim too, and 13 of 15 does.
        let early = json!({"case3": case(22.0, 1.0, [-130.0, -10.0], json!({"arrival": 15}))});
        assert_eq!(holds(&claims(&early), "case3.arrives_on_time"), false);
        let few = json!({"case3": case(22.0, 1.0, [-20.0, -10.0], json!({"arrival": 13, "time_limit": 2}))});
        assert_eq!(holds(&claims(&few), "case3.arrives_on_time"), false);
        // A plan without the navigator has no claims.
        let none = json!({"case1": {"planner": {}}});
        assert_eq!(claims(&none)["judged"], 0);
    }
}
