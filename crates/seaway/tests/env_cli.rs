//! `seaway env …` and `seaway eval` as a user runs them.

mod common;
use common::{ok_json, refused, seaway};

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("seaway-env-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn currents_answer_each_point_from_the_globcurrent_grid_and_the_embedded_model() {
    let pts = tmp("points.csv");
    std::fs::write(
        &pts,
        "lat,lon,time\n-40.125,14.875,2002-01-16T12:00:00Z\n5.8,80.5,2025-02-15T00:00:00Z\n",
    )
    .unwrap();
    let grid = "../../data/currents/globcurrent_agulhas_2002_monthly_mean.csv.gz";
    let v = ok_json(&seaway(&[
        "env",
        "currents",
        "--grid",
        grid,
        "--points",
        pts.to_str().unwrap(),
        "--json",
    ]));
    // Mid-January at a grid node: the January value of the file, within the time weighting.
    let u = v[0]["u_ms"].as_f64().unwrap();
    assert!((u - -0.0242).abs() < 0.01, "{u}");
    for k in ["u_ms", "v_ms", "speed_kn", "dir_to_deg"] {
        assert!(v[1][k].is_number(), "{k}");
    }
    let on_case1 = [
        "env",
        "currents",
        "--scenario",
        "case1",
        "--points",
        pts.to_str().unwrap(),
    ];
    let v = ok_json(&seaway(&[&on_case1[..], &["--json"]].concat()));
    // February off southern Sri Lanka: the North-East Monsoon Current sets west.
    assert!(v[1]["u_ms"].as_f64().unwrap() < -0.1, "{}", v[1]);

    // A bad point is refused with its line and column: what the command says of `text`.
    let bad_points = |text: &str| {
        std::fs::write(&pts, text).unwrap();
        refused(&on_case1)
    };
    let err = bad_points("lat,lon,time\n5.8,east,2025-02-15T00:00:00Z\n");
    assert!(err.contains("line 2") && err.contains("`lon`"), "{err}");
    // Off the globe: refused, not answered with "no current".
    let err = bad_points("lat,lon,time\n95,80,2025-02-15T00:00:00Z\n");
    assert!(
        err.contains("line 2, column `lat`: latitude 95 is outside"),
        "{err}"
    );
}

#[test]
fn eval_prints_the_documented_shape_and_render_writes_a_png() {
    let v = ok_json(&seaway(&[
        "eval",
        "--policy",
        "straight",
        "--scenario",
        "case3",
        "--seeds",
        "2",
        "--json",
    ]));
    assert_eq!(v["scenario"], "case3");
    assert_eq!(v["policy"], "straight");
    assert_eq!(v["episodes"].as_array().unwrap().len(), 2);
    for k in ["ar", "afc", "ass", "arrival_rate", "co2_t", "min_cpa_nm"] {
        assert!(v["mean"].get(k).is_some(), "mean.{k}");
    }
    assert_eq!(v["mean"]["arrival_rate"], 1.0);
    // No episodes: refused, rather than a mean of nothing.
    let err = refused(&["eval", "--policy", "straight", "--seeds", "0"]);
    assert!(err.contains("--seeds must be at least 1"), "{err}");

    let png = tmp("frame.png");
    let r = ok_json(&seaway(&[
        "env",
        "render",
        "--scenario",
        "case1",
        "--seed",
        "0",
        "--step",
        "5",
        "--out",
        png.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(r["step"], 5);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");

    let bad = tmp("bad.toml");
    let toml = "name = \"x\"\n[time]\nstart = \"2024-02-08T00:00:00Z\"\nwindow_h = 21.0\n\
                step_min = 10.0\n[route]\nfrom = [5.60, 78.50]\nto = [5.90, 82.20]\n\
                [own_ship]\nstw_min_kn = -3.0\n";
    std::fs::write(&bad, toml).unwrap();
    let err = refused(&[
        "eval",
        "--policy",
        "straight",
        "--scenario",
        bad.to_str().unwrap(),
    ]);
    assert!(err.contains("own_ship.stw_min_kn"), "{err}");
}

#[test]
fn bench_prints_throughput_parts_floor_and_memory() {
    let v = ok_json(&seaway(&[
        "env", "bench", "--envs", "4", "--steps", "20", "--json",
    ]));
    for k in [
        "steps_per_s",
        "step_us_one_thread",
        "observation_floor_steps_per_s",
        "copy_mib",
        "shared_mib",
        "memory_64_copies_mib",
    ] {
        assert!(v[k].as_f64().unwrap() > 0.0, "{k}: {}", v[k]);
    }
    assert!(v["step_parts_us_one_thread"]["safety_dcpa_tcpa"].is_number());
    assert_eq!(v["steps"], 80);
}
