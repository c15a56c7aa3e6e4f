//! `seaway route plan` and `seaway eval --policy optimal` as a user runs them.

mod common;
use common::{ok_json, refused, seaway};

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("seaway-route-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn the_least_fuel_plan_is_what_the_environment_charges_and_beats_the_planner() {
    let out = tmp("plan.csv");
    let p = ok_json(&seaway(&[
        "route",
        "plan",
        "--scenario",
        "case1",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]));
    for k in [
        "fuel_t",
        "co2_t",
        "distance_nm",
        "arrival",
        "arrival_vs_deadline_min",
        "solve_s",
    ] {
        assert!(!p[k].is_null(), "--json has {k}");
    }
    assert!(p["arrival_vs_deadline_min"].as_f64().unwrap() <= 0.0);
    assert!(p["graph"]["nodes"].as_u64().unwrap() > 1000);
    assert!(p["graph"]["edges"].as_u64().unwrap() > p["graph"]["nodes"].as_u64().unwrap());
    let wps = p["waypoints"].as_array().unwrap();
    assert!(wps.len() >= 2);
    for k in [
        "lat_deg",
        "lon_deg",
        "time",
        "eta_h",
        "stw_kn",
        "distance_nm",
        "fuel_t",
    ] {
        assert!(!wps[1][k].is_null(), "waypoints have {k}");
    }
    let last = wps.last().unwrap();
    assert_eq!(last["fuel_t"], p["fuel_t"]);
    // The steps as CSV, and the plan with its options beside them.
    let csv = std::fs::read_to_string(&out).unwrap();
    assert!(csv.starts_with("step,time,lat_deg,lon_deg,heading_deg,stw_kn"));
    assert_eq!(
        csv.lines().count() - 1,
        p["stw_schedule_kn"].as_array().unwrap().len()
    );
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap())
            .unwrap();
    assert_eq!(js["plan"]["fuel_t"], p["fuel_t"]);
    assert_eq!(js["objective"], "fuel");

    // The environment sails it on held-out traffic and charges the plan's fuel, every seed.
    let ev = |policy: &str| {
        ok_json(&seaway(&[
            "eval",
            "--policy",
            policy,
            "--scenario",
            "case1",
            "--seeds",
            "2",
            "--json",
        ]))
    };
    let opt = ev("optimal");
    for e in opt["episodes"].as_array().unwrap() {
        assert_eq!(e["outcome"], "arrival");
        assert_eq!(e["afc"], p["fuel_t"], "AFC is the plan's fuel");
    }
    let planner = ev("planner");
    let (a, b) = (
        opt["mean"]["afc"].as_f64().unwrap(),
        planner["mean"]["afc"].as_f64().unwrap(),
    );
    assert!(a < b, "optimal {a} t vs planner {b} t");
    // With the planner's track fixed, only the speeds planned: between the two.
    let fixed = ok_json(&seaway(&[
        "route",
        "plan",
        "--scenario",
        "case1",
        "--track",
        "planner",
        "--json",
    ]));
    let f = fixed["fuel_t"].as_f64().unwrap();
    assert!(fixed["graph"].is_null());
    assert!(f < b && f >= a - 1e-9, "fixed track {f} t");
}

#[test]
fn what_cannot_be_planned_is_refused_with_its_cause_and_nothing_written() {
    let scn = tmp("walled.toml");
    // Within this region Sri Lanka walls the west coast off from the east.
    std::fs::write(
        &scn,
        r#"name = "walled"
[region]
lat_min = 6.5
lat_max = 9.0
lon_min = 79.0
lon_max = 82.5
[time]
start = "2024-02-08T00:00:00Z"
window_h = 20.0
[route]
from = [7.5, 79.6]
to = [7.5, 82.0]
[traffic]
source = "none"
"#,
    )
    .unwrap();
    let out = tmp("never.csv");
    let err = refused(&[
        "route",
        "plan",
        "--scenario",
        scn.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(err.contains("enclosed by land"), "{err}");
    assert!(!out.exists(), "nothing written");
    // A deadline no speed in the ship's range meets: says the fastest time.
    let short = tmp("short.toml");
    std::fs::write(
        &short,
        std::fs::read_to_string(&scn)
            .unwrap()
            .replace("lat_min = 6.5", "lat_min = 4.0")
            .replace("window_h = 20.0", "window_h = 6.0"),
    )
    .unwrap();
    let err = refused(&["route", "plan", "--scenario", short.to_str().unwrap()]);
    assert!(
        err.contains("the deadline cannot be met") && err.contains("15 kn"),
        "{err}"
    );
    let err = refused(&["route", "plan", "--objective", "cheap"]);
    assert!(err.contains("--objective"), "{err}");
    let err = refused(&[
        "route",
        "plan",
        "--fuel-model",
        tmp("missing.json").to_str().unwrap(),
    ]);
    assert!(err.contains("missing.json"), "{err}");
}
