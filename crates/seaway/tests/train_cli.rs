//! `seaway train` as a user runs it: the run folder, SIGKILL mid-run and `--resume`, then
//! `seaway eval --run`.

mod common;
use common::{ok_json, seaway};

use serde_json::Value;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn rows(dir: &std::path::Path) -> Vec<Vec<String>> {
    let t = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    t.lines()
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect()
}

#[test]
fn a_run_killed_mid_way_resumes_without_losing_or_repeating_episodes() {
    let dir = std::env::temp_dir().join(format!("seaway-train-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.display().to_string();
    let episodes = 12;
    let mut child = Command::new(env!("CARGO_BIN_EXE_seaway"))
        .args([
            "train",
            "--algo",
            "ppo",
            "--scenario",
            "case1",
            "--episodes",
            &episodes.to_string(),
            "--seed",
            "3",
            "--envs",
            "4",
            "--n-steps",
            "8",
            "--batch-size",
            "16",
            "--epochs",
            "1",
            "--out",
            &d,
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill it (SIGKILL) once a checkpoint exists and some episodes are written, before the end.
    let t0 = Instant::now();
    loop {
        std::thread::sleep(Duration::from_millis(20));
        let n = std::fs::read_to_string(dir.join("episodes.csv"))
            .map(|t| t.lines().count().saturating_sub(1))
            .unwrap_or(0);
        if dir.join("checkpoint").exists() && n >= 1 {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no checkpoint in 2 min"
        );
        if let Some(s) = child.try_wait().unwrap() {
            panic!("training ended before it could be killed: {s}");
        }
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    let before = rows(&dir).len();
    assert!(before < episodes, "killed after all {before} episodes");

    let v = ok_json(&seaway(&["train", "--resume", &d, "--json"]));
    let done = v["episodes"].as_u64().unwrap();
    assert!(done >= episodes as u64, "{done}");
    let rows = self::rows(&dir);
    let ids: Vec<u64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    assert_eq!(
        ids,
        (0..done).collect::<Vec<_>>(),
        "each episode once, in order"
    );
    // Traffic seeds are never reused: resumed episodes start from the saved counters.
    let mut seeds: Vec<&String> = rows.iter().map(|r| &r[2]).collect();
    seeds.sort();
    seeds.dedup();
    assert_eq!(seeds.len(), rows.len());
    // A larger budget continues the same run.
    let v = ok_json(&seaway(&[
        "train",
        "--resume",
        &d,
        "--episodes",
        &(done + 2).to_string(),
        "--json",
    ]));
    let more = v["episodes"].as_u64().unwrap();
    assert!(more >= done + 2);
    let ids: Vec<u64> = self::rows(&dir)
        .iter()
        .map(|r| r[0].parse().unwrap())
        .collect();
    assert_eq!(ids, (0..more).collect::<Vec<_>>());
    let cfg: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("config.json")).unwrap()).unwrap();
    assert_eq!(cfg["algo"], "ppo");
    assert_eq!(cfg["scenario"]["name"], "case1");

    let e = ok_json(&seaway(&[
        "eval",
        "--run",
        &d,
        "--scenario",
        "case1",
        "--seeds",
        "2",
        "--json",
    ]));
    assert_eq!(e["episodes"].as_array().unwrap().len(), 2);
    for k in ["ar", "afc", "ass", "arrival_rate", "co2_t", "min_cpa_nm"] {
        assert!(e["mean"].get(k).is_some(), "mean.{k}");
    }
    let o = seaway(&["train", "--algo", "sac", "--out", &format!("{d}-x")]);
    assert!(!o.status.success());

    // A run set up under older environment dynamics (before `env_version`) does not resume.
    assert_eq!(cfg["env_version"], 2);
    let mut old = cfg.clone();
    old.as_object_mut().unwrap().remove("env_version");
    std::fs::write(dir.join("config.json"), old.to_string()).unwrap();
    let o = seaway(&[
        "train",
        "--resume",
        &d,
        "--episodes",
        &(more + 2).to_string(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("config.json") && err.contains("environment version 1"),
        "{err}"
    );
}
