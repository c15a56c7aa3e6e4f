//! `seaway traffic train | sample | eval` as a user runs them, on a small generated set.

mod common;
use common::{ok_json, seaway};

#[test]
fn train_sample_eval_and_resume() {
    let d = std::env::temp_dir().join(format!("seaway-traffic-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let p = |n: &str| d.join(n).display().to_string();
    ok_json(&seaway(&[
        "ais",
        "synth",
        "--hours",
        "8",
        "--vessels",
        "40",
        "--seed",
        "1",
        "--out",
        &p("t.parquet"),
        "--json",
    ]));
    let t = ok_json(&seaway(&[
        "traffic",
        "train",
        "--tracks",
        &p("t.parquet"),
        "--out",
        &p("dm"),
        "--len",
        "16",
        "--steps",
        "30",
        "--diffusion-steps",
        "50",
        "--batch-size",
        "32",
        "--holdout",
        "0.25",
        "--seed",
        "2",
        "--learning-rate",
        "0.0005",
        "--json",
    ]));
    assert_eq!(t["steps"], 30);
    let cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("dm/config.json")).unwrap()).unwrap();
    assert_eq!(cfg["model"]["learning_rate"], 0.0005);
    assert_eq!(cfg["model"]["channels"], 64);
    assert!(t["heldout_tracks"].as_u64().unwrap() > 0);
    for f in [
        "config.json",
        "train.parquet",
        "heldout.parquet",
        "losses.csv",
        "checkpoint",
    ] {
        assert!(d.join("dm").join(f).exists(), "{f}");
    }
    // Resuming a finished run is a no-op that keeps its state.
    let r = ok_json(&seaway(&[
        "traffic",
        "train",
        "--resume",
        &p("dm"),
        "--json",
    ]));
    assert_eq!(r["steps"], 30);
    // --steps with --resume extends the budget from the last checkpoint.
    let r = ok_json(&seaway(&[
        "traffic",
        "train",
        "--resume",
        &p("dm"),
        "--steps",
        "40",
        "--json",
    ]));
    assert_eq!(r["steps"], 40);
    let losses = std::fs::read_to_string(d.join("dm/losses.csv")).unwrap();
    assert!(
        losses.lines().last().unwrap().starts_with("40,"),
        "{losses}"
    );

    // n tracks by DDIM-5 with a sampling seed and lanes (`""`: the default).
    let sample_n = |n: &str, seed: &str, lanes: &str, out: &str| {
        let lanes = if lanes.is_empty() {
            vec![]
        } else {
            vec!["--lane-margin-nm", lanes]
        };
        ok_json(&seaway(
            &[
                "traffic",
                "sample",
                "--model",
                &p("dm"),
                "--n",
                n,
                "--sampler",
                "ddim",
                "--steps",
                "5",
                "--seed",
                seed,
            ]
            .into_iter()
            .chain(lanes)
            .chain(["--out", &p(out), "--json"])
            .collect::<Vec<_>>(),
        ))
    };
    let sample = |seed: &str, out: &str| sample_n("12", seed, "", out);
    let s = sample("3", "g.parquet");
    assert_eq!(s["tracks"], 12);
    // The generated file is a tracks file like any other.
    let st = ok_json(&seaway(&["ais", "stats", &p("g.parquet"), "--json"]));
    assert_eq!(st["tracks"], 12);

    // `traffic eval` of generated files against the held-out tracks, with the baselines.
    let eval = |generated: &[&str]| {
        let mut args = vec!["traffic", "eval", "--real"];
        let (real, train) = (p("dm/heldout.parquet"), p("dm/train.parquet"));
        let gens: Vec<String> = generated.iter().map(|g| p(g)).collect();
        args.push(&real);
        args.push("--generated");
        args.extend(gens.iter().map(|g| g.as_str()));
        args.extend(["--train", &train, "--json"]);
        ok_json(&seaway(&args))
    };
    let e = eval(&["g.parquet"]);
    assert!(e["train_lovo_nn_dist_nm"].is_number());
    for src in ["generated", "random_walk", "replay"] {
        for k in [
            "jsd_sog",
            "jsd_step",
            "jsd_turn",
            "jsd_density",
            "land_fraction",
            "nn_dist_nm",
        ] {
            assert!(e[src].get(k).is_some(), "{src}.{k}");
        }
        let j = e[src]["jsd_sog"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&j));
    }
    assert_eq!(
        e["replay"]["nn_dist_nm"], 0.0,
        "replayed windows are copies"
    );
    assert!(e["heldout_nn_dist_nm"].as_f64().unwrap() > 0.0);

    // Several generated files: each measure is their mean, with its sd, and the baselines are
    // drawn as many times; the first draw is the single-file table's.
    sample("4", "g2.parquet");
    let e2 = eval(&["g.parquet", "g2.parquet"]);
    assert_eq!(e2["samples"], 2);
    for src in ["generated", "random_walk", "replay"] {
        let (m, sd) = (
            e2[src]["jsd_turn"].as_f64().unwrap(),
            e2[src]["sd"]["jsd_turn"].as_f64().unwrap(),
        );
        let first = e[src]["jsd_turn"].as_f64().unwrap();
        // Two values: their mean ± sd (population or sample) reaches the first.
        assert!(
            (m - first).abs() <= sd * 1.5 + 1e-12,
            "{src}: {m} ± {sd} vs {first}"
        );
    }

    // Lanes: `auto` (the default) keeps samples within the training set's leave-one-vessel-out
    // distance of the training traffic, `off` does not; more of the lanes' samples lie in it.
    assert!(s["lane_margin_nm"].as_f64().unwrap() > 0.0, "{s}");
    let lanes_sample = |margin: &str, out: &str| sample_n("40", "5", margin, out);
    let off = lanes_sample("off", "off.parquet");
    assert!(off["lane_margin_nm"].is_null());
    let on = lanes_sample("2", "on.parquet");
    assert_eq!(on["lane_margin_nm"], 2.0);
    let (train, _) = seaway_ais::tracks::read_tracks(&d.join("dm/train.parquet")).unwrap();
    let lanes = seaway_ais::support::LaneSupport::from_tracks(&train, 1.0, 2.0).unwrap();
    let inside = |f: &str| {
        let (t, _) = seaway_ais::tracks::read_tracks(&d.join(f)).unwrap();
        let pts: Vec<_> = t.iter().flat_map(|t| &t.points).collect();
        pts.iter()
            .filter(|p| lanes.contains(p.lat_deg, p.lon_deg))
            .count() as f64
            / pts.len() as f64
    };
    let (f_off, f_on) = (inside("off.parquet"), inside("on.parquet"));
    assert!(
        f_on > f_off || f_on == 1.0,
        "in the lanes: {f_on} with, {f_off} without"
    );
    // A bad option value is refused with what was wrong, and nothing is written.
    let (sample, train) = (
        ["sample", "--model", &p("dm"), "--out", &p("x.parquet")],
        ["train", "--tracks", &p("t.parquet"), "--out", &p("dm-bad")],
    );
    let refused = |cmd: &[&str; 5], flag: &str, value: &str| {
        let mut args = vec!["traffic"];
        args.extend_from_slice(cmd);
        args.extend_from_slice(&[flag, value]);
        let o = seaway(&args);
        assert!(!o.status.success());
        assert!(!d.join("x.parquet").exists() && !d.join("dm-bad").join("checkpoint").exists());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    assert!(refused(&sample, "--lane-margin-nm", "wide").contains("`wide`: a distance in nm"));
    assert!(refused(&sample, "--sampler", "gan").contains("ddpm or ddim"));
    assert!(refused(&sample, "--n", "0").contains("--n must be at least 1"));
    assert!(refused(&sample, "--steps", "0").contains("--steps must be at least 1"));
    assert!(refused(&train, "--learning-rate", "0").contains("--learning-rate 0: above 0"));
    assert!(refused(&train, "--channels", "0").contains("--channels must be at least 1"));
    assert!(refused(&train, "--stride", "0").contains("--stride must be at least 1"));
    assert!(refused(&train, "--steps", "0").contains("--steps must be at least 1"));
}
