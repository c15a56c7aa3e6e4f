//! `seaway experiment` end to end on a tiny plan: every stage runs, the report's tables say
//! what metrics.json says, figures are written, a rerun reuses finished work, and the report
//! renders in a real browser (headless Chromium).

mod common;
use common::seaway;
use seaway_report::report::html_row;
use serde_json::Value;
use std::path::{Path, PathBuf};

const TINY: &str = r#"
title = "tiny"
seed = 1
[fuel]
vessels = 12
days = 12
models = ["gbdt", "rf"]
tune = false
trees = 20
scatter_points = 100
[traffic]
hours = 6
vessels = 40
len = 16
steps = 10
samples = 12
sampler_steps = 4
lanes = "auto"
[agents]
methods = ["crl", "cl_abddqn", "cl_a2c", "ddpg", "crl_wo_cl", "crl_potential", "pilot"]
cases = ["case1"]
episodes = 1
seeds = [0]
eval_seeds = 1
envs = 2
"#;

/// The rows of a case table: the paper's five methods, seaway's CRL with potential-based
/// progress and its navigator, and the three reference policies.
const ROWS: [&str; 10] = [
    "crl",
    "cl_abddqn",
    "cl_a2c",
    "ddpg",
    "crl_wo_cl",
    "crl_potential",
    "pilot",
    "straight",
    "planner",
    "optimal",
];

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("seaway-exp-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// `seaway experiment --config PLAN --out OUT EXTRA…`.
fn experiment(plan: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let args = [
        "experiment",
        "--config",
        plan.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    seaway(&[&args[..], extra].concat())
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A case table without its rows' training times (measured, so never the same twice).
fn untimed(case: &Value) -> Value {
    let mut c = case.clone();
    for row in c.as_object_mut().unwrap().values_mut() {
        row.as_object_mut().unwrap().remove("training_wall_s");
    }
    c
}

/// "a ± b" or "a" as numbers ("–" as none).
fn cell_numbers(c: &str) -> Vec<f64> {
    c.split('±').filter_map(|x| x.trim().parse().ok()).collect()
}

fn close(cell: f64, want: f64) -> bool {
    (cell - want).abs() <= 0.051 + 1e-3 * want.abs()
}

#[test]
fn a_tiny_plan_runs_end_to_end_and_the_report_agrees_with_metrics_json() {
    let d = tmp("e2e");
    let plan = d.join("plan.toml");
    std::fs::write(&plan, TINY).unwrap();
    let out = d.join("results");
    // Two training runs at a time, in worker processes; `--jobs 1` follows below.
    let o = experiment(&plan, &out, &["--jobs", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("report.html"));
    assert!(
        out.join("runs/case1/crl-s0.log").exists(),
        "the worker's log"
    );
    assert!(
        out.join("runs/case1/ddpg-s0/evaluation.json").exists(),
        "the worker's evaluation, read back by the report"
    );

    let m = read_json(&out.join("metrics.json"));
    for k in ["fuel", "case1", "ablation", "traffic"] {
        assert!(m.get(k).is_some(), "metrics.json has {k}");
    }
    for k in ROWS {
        assert_eq!(m["case1"][k]["episodes"], 1, "{k} was evaluated once");
    }
    assert!(m["ablation"]["case1"]["crl"].is_object());
    assert!(m["traffic"]["generated"]["jsd_sog"].is_number());
    assert!(
        m["traffic"]["lane_margin_nm"].as_f64() > Some(0.0),
        "lanes = \"auto\""
    );
    assert!(m["fuel"]["gbdt"]["r2"].is_number());
    let stage = &m["meta"]["stage_wall_s"];
    for k in ["fuel", "traffic", "training_runs"] {
        assert!(stage[k].as_f64().is_some_and(|s| s > 0.0), "{k}: {stage}");
    }
    // How busy the cores were: CPU time within cores × wall time, over the invocation and
    // over its worker processes' training, and the report says it.
    let u = &m["meta"]["core_use"];
    let cores = m["meta"]["machine"]["cores"].as_f64().unwrap();
    let (cpu_s, wall_s) = (
        u["cpu_s"].as_f64().unwrap(),
        m["meta"]["wall_s"].as_f64().unwrap(),
    );
    assert!(cpu_s > 0.0 && cpu_s <= cores * wall_s * 1.05, "{u}");
    let idle = u["idle_core_s"].as_f64().unwrap();
    assert!(
        (idle - (cores * wall_s - cpu_s).max(0.0)).abs() < 1e-6,
        "{u}"
    );
    let (wi, ww) = (
        u["workers_idle_core_s"].as_f64().unwrap(),
        u["workers_wall_s"].as_f64().unwrap(),
    );
    assert!(
        ww > 0.0 && ww <= wall_s && (0.0..=cores * ww).contains(&wi),
        "{u}"
    );
    // The machine it ran on is named, in metrics.json and in the report's set-up.
    let cpu = m["meta"]["machine"]["cpu"]
        .as_str()
        .expect("meta.machine.cpu");
    assert!(!cpu.is_empty() && m["meta"]["machine"]["cores"].as_u64() >= Some(1));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains(&format!("Idle core-time: {idle:.0} of its")),
        "{md}"
    );
    assert!(
        md.contains(&format!("threads of {cpu}")),
        "set-up names {cpu}"
    );
    // The planner arrives in case 1 (the environment issue's reference result), and so does the
    // least-fuel plan, by the deadline, burning no more than the planner (the planner's own
    // voyage is one of the plan's candidates, and both sail blind through the same traffic),
    // even with this plan's GBDT, learned from a few hundred records.
    assert_eq!(m["case1"]["planner"]["arrival_rate"]["mean"], 1.0);
    let opt = &m["case1"]["optimal"];
    assert_eq!(opt["arrival_rate"]["mean"], 1.0);
    assert!(opt["arrival_vs_deadline_min"]["mean"].as_f64().unwrap() <= 0.0);
    assert_eq!(opt["fuel_above_optimal_pct"], 0.0);
    assert!(
        opt["fuel_above_planner_pct"]
            .as_f64()
            .is_some_and(|p| p <= 0.0),
        "{opt}"
    );
    // Every row that arrives has its sustainability gap, over its arrivals; one that never
    // arrives has none (its episodes stopped burning early).
    for k in ROWS {
        let r = &m["case1"][k];
        let arrived = r["arrival_rate"]["mean"].as_f64().unwrap_or(0.0) > 0.0;
        assert_eq!(r["afc_arrived"].is_object(), arrived, "{k}: {r}");
        for gap in ["fuel_above_optimal_pct", "fuel_above_planner_pct"] {
            assert_eq!(r[gap].is_number(), arrived, "{k}: {gap} {}", r[gap]);
        }
    }

    // Every cell of every table is the metrics.json value it claims to be.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let mut checked = 0;
    for method in ROWS {
        let row = html_row(&html, "case1", method).unwrap_or_else(|| panic!("row {method}"));
        assert_eq!(row.len(), 10);
        for (col, text) in row {
            let v = &m["case1"][method][&col];
            let nums = cell_numbers(&text);
            if v.is_null() {
                assert_eq!(text, "–", "{method}.{col}");
                continue;
            }
            if let Some(pct) = v.as_f64() {
                assert!(close(nums[0], pct), "{method}.{col}: cell {text} vs {v}");
                checked += 1;
                continue;
            }
            assert!(
                close(nums[0], v["mean"].as_f64().unwrap())
                    && close(nums[1], v["sd"].as_f64().unwrap()),
                "{method}.{col}: cell {text} vs {v}"
            );
            checked += 1;
        }
    }
    for model in ["gbdt", "rf"] {
        for (col, text) in html_row(&html, "fuel", model).unwrap() {
            assert!(close(
                cell_numbers(&text)[0],
                m["fuel"][model][&col].as_f64().unwrap()
            ));
            checked += 1;
        }
    }
    for row in ["crl_wo_cl", "crl_potential"] {
        for (col, text) in html_row(&html, "ablation", &format!("case1.{row}")).unwrap() {
            let v = &m["ablation"]["case1"][row][&col];
            if let Some(want) = v["mean"].as_f64().or(v.as_f64()) {
                assert!(close(cell_numbers(&text)[0], want), "ablation {row}.{col}");
            }
        }
    }
    let potential = read_json(&out.join("runs/case1/crl_potential-s0/config.json"));
    assert_eq!(
        potential["scenario"]["reward"]["progress_discount"], 0.99,
        "crl_potential trains with potential-based progress"
    );
    // seaway's navigator: trained in the plan mode, its section's cells are metrics.json's, and
    // its seven claims are judged.
    let pilot = read_json(&out.join("runs/case1/pilot-s0/config.json"));
    assert_eq!(pilot["scenario"]["action"]["mode"], "plan");
    // Every claim is there; all are judged but the two on the fuel of arrivals, which wait
    // for one (a policy of this budget may not arrive).
    let claims = m["navigator"]["claims"]
        .as_array()
        .expect("navigator claims");
    assert_eq!(claims.len(), 7, "{}", m["navigator"]);
    let judged = claims.iter().filter(|c| !c["holds"].is_null()).count();
    assert_eq!(m["navigator"]["judged"], judged);
    let arrivals = m["case1"]["pilot"]["outcomes"]["arrival"]
        .as_u64()
        .unwrap_or(0);
    assert_eq!(
        judged,
        if arrivals > 0 { 7 } else { 5 },
        "{}",
        m["navigator"]
    );
    for who in ["pilot", "planner", "optimal"] {
        let row = html_row(&html, "navigator", &format!("case1.{who}"))
            .unwrap_or_else(|| panic!("navigator row {who}"));
        for (col, text) in row {
            if let Some(want) = m["case1"][who][&col]["mean"].as_f64() {
                assert!(close(cell_numbers(&text)[0], want), "navigator {who}.{col}");
                checked += 1;
            }
        }
    }
    assert!(md.contains("seaway's navigator"), "the report's section");
    for (col, text) in html_row(&html, "traffic", "random_walk").unwrap() {
        if let Some(want) = m["traffic"]["random_walk"][&col].as_f64() {
            assert!(close(cell_numbers(&text)[0], want), "traffic.{col}");
            checked += 1;
        }
    }
    // The environment's fuel rate by speed: each cell is metrics.json's, and the physics rises.
    let curve = m["meta"]["env_fuel_speed_curve"]["rows"]
        .as_array()
        .expect("env_fuel_speed_curve");
    assert_eq!(curve.len(), 6);
    for r in curve {
        let key = format!("{:.1}", r["stw_kn"].as_f64().unwrap());
        for (col, text) in html_row(&html, "env_fuel", &key).unwrap_or_else(|| panic!("{key}")) {
            match r[&col].as_f64() {
                Some(want) => assert!(close(cell_numbers(&text)[0], want), "env_fuel {key} {col}"),
                None => assert_eq!(text, "–", "env_fuel {key} {col}"),
            }
            checked += 1;
        }
    }
    let physics: Vec<f64> = curve
        .iter()
        .map(|r| r["physics_mt_per_h"].as_f64().unwrap())
        .collect();
    assert!(physics.windows(2).all(|w| w[1] > w[0]), "{physics:?}");
    // The paper's findings: each row says what metrics.json's `paper` key says.
    let findings = m["paper"]["findings"].as_array().expect("paper findings");
    assert!(findings.len() >= 23);
    assert!(m["case1"]["crl"]["training_early"]["mean"].is_number());
    assert!(
        m["case1"]["planner"]["training_early"].is_null(),
        "no training"
    );
    for r in findings {
        let id = r["id"].as_str().unwrap();
        let row: std::collections::HashMap<String, String> = html_row(&html, "paper", id)
            .unwrap_or_else(|| panic!("finding {id}"))
            .into_iter()
            .collect();
        assert_eq!(row["here"], r["here"].as_str().unwrap(), "{id}");
        let yes_no = match r["agrees"].as_bool() {
            Some(true) => "yes",
            Some(false) => "no",
            None => "–",
        };
        assert_eq!(row["agrees"], yes_no, "{id}");
    }
    // Case 1 has all four of the paper's methods, so its findings are judged.
    let safest = findings
        .iter()
        .find(|r| r["id"] == "case1.crl_safest")
        .unwrap();
    assert!(safest["agrees"].is_boolean(), "{safest}");
    assert!(checked > 50, "{checked} cells checked");

    for f in [
        "fuel_scatter",
        "case1_map",
        "case1_training",
        "traffic_tracks",
    ] {
        for ext in ["svg", "png"] {
            let p = out.join("figures").join(format!("{f}.{ext}"));
            assert!(
                std::fs::metadata(&p)
                    .map(|m| m.len() > 500)
                    .unwrap_or(false),
                "{}",
                p.display()
            );
        }
        assert!(
            html.contains(&format!("id=\"fig-{f}\"")),
            "{f} is in the page"
        );
    }
    assert!(std::fs::read_to_string(out.join("report.md"))
        .unwrap()
        .contains("| crl |"));
    assert!(out.join("config.json").exists());
    assert!(out.join("runs/case1/crl-s0/config.json").exists());

    // A rerun reuses every finished part: no run trains again.
    let csv = out.join("runs/case1/ddpg-s0/episodes.csv");
    let before = std::fs::read(&csv).unwrap();
    let ck = std::fs::read_to_string(out.join("runs/case1/crl-s0/checkpoint")).unwrap();
    // With worker processes (more than one core) each run keeps a log of the work done.
    let log = out.join("runs/case1/ddpg-s0.log");
    let log_before = std::fs::read(&log).ok();
    let o = experiment(&plan, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(&csv).unwrap(), before);
    assert_eq!(
        std::fs::read(&log).ok(),
        log_before,
        "a run reused whole adds nothing to its log"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("runs/case1/crl-s0/checkpoint")).unwrap(),
        ck
    );
    let m2 = read_json(&out.join("metrics.json"));
    assert_eq!(m2["case1"], m["case1"], "same plan, same numbers");

    // The runs trained in worker processes (`--jobs 2`) give what one process gives.
    let one = d.join("one");
    std::fs::create_dir_all(&one).unwrap();
    for stage in ["fuel", "traffic"] {
        copy_dir(&out.join(stage), &one.join(stage));
    }
    let o = experiment(&plan, &one, &["--jobs", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        untimed(&read_json(&one.join("metrics.json"))["case1"]),
        untimed(&m["case1"]),
        "--jobs 1 and --jobs 2 agree"
    );

    // An interrupted fuel stage resumes model by model: without its result and with one
    // model's file gone, the rerun refits that model alone and the table is the same.
    let gbdt_file = out.join("fuel/model-gbdt.json");
    let gbdt_before = std::fs::read(&gbdt_file).unwrap();
    std::fs::remove_file(out.join("fuel/result.json")).unwrap();
    std::fs::remove_file(out.join("fuel/model-rf.json")).unwrap();
    let o = experiment(&plan, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(&gbdt_file).unwrap(), gbdt_before, "gbdt kept");
    assert!(out.join("fuel/model-rf.json").exists(), "rf fitted again");
    let m3 = read_json(&out.join("metrics.json"));
    for k in ["gbdt", "rf"] {
        for c in ["mae", "rmse", "r2"] {
            assert_eq!(m3["fuel"][k][c], m["fuel"][k][c], "fuel.{k}.{c}");
        }
    }

    // Sampling the traffic otherwise (here without lanes) keeps the diffusion model and trains
    // the runs again: they trained on the traffic sampled before.
    let dm_ck = std::fs::read_to_string(out.join("traffic/dm/checkpoint")).unwrap();
    let stamp = out.join("runs/case1/ddpg-s0/traffic.crc32");
    let stamp_before = std::fs::read_to_string(&stamp).unwrap();
    std::fs::write(&plan, TINY.replace("lanes = \"auto\"", "lanes = \"off\"")).unwrap();
    let o = experiment(&plan, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(out.join("traffic/dm/checkpoint")).unwrap(),
        dm_ck,
        "the diffusion model is kept"
    );
    assert_ne!(
        std::fs::read_to_string(&stamp).unwrap(),
        stamp_before,
        "the run trained on the new traffic"
    );
    let m4 = read_json(&out.join("metrics.json"));
    assert_eq!(m4["fuel"]["gbdt"]["r2"], m["fuel"]["gbdt"]["r2"]);

    // A results folder that moved keeps its runs: they name their traffic by content.
    let moved = d.join("moved");
    copy_dir(&out, &moved);
    let o = experiment(&plan, &moved, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "runs/case1/ddpg-s0/episodes.csv",
        "runs/case1/crl-s0/checkpoint",
    ] {
        assert_eq!(
            std::fs::read(moved.join(f)).unwrap(),
            std::fs::read(out.join(f)).unwrap(),
            "{f} kept"
        );
    }
    assert_eq!(read_json(&moved.join("metrics.json"))["case1"], m4["case1"]);

    // A packed record (no weights, no records, no fuel models) carried into an empty folder
    // gives the same tables without training anything: the fuel stage fits its GBDT again
    // (the runs' stamps hold it to the same bytes) and every finished run is reused.
    let packed = d.join("packed");
    let o = experiment(&plan, &out, &["--pack", packed.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("7/7 runs finished"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    for left_out in [
        "fuel/records.csv",
        "fuel/gbdt.json",
        "runs/case1/crl-s0/fuel_model.json",
    ] {
        assert!(!packed.join(left_out).exists(), "{left_out} is not packed");
    }
    let ck = std::fs::read_to_string(packed.join("runs/case1/crl-s0/checkpoint")).unwrap();
    assert!(
        packed
            .join("runs/case1/crl-s0")
            .join(ck.trim())
            .join("state.json")
            .exists()
            && !packed
                .join("runs/case1/crl-s0")
                .join(ck.trim())
                .join("model.bpk")
                .exists(),
        "a checkpoint's state without its weights"
    );
    let again = d.join("again");
    copy_dir(&packed, &again);
    let o = experiment(&plan, &again, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        !String::from_utf8_lossy(&o.stderr).contains("training it"),
        "no run trains again: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(again.join("report.html").exists());
    let m5 = read_json(&again.join("metrics.json"));
    for k in ["fuel", "traffic", "case1", "ablation"] {
        assert_eq!(m5[k], m4[k], "{k} from the packed record");
    }
    // Judging a packed run on other seeds needs its weights: a clear refusal, not a retrain.
    let more = TINY
        .replace("lanes = \"auto\"", "lanes = \"off\"")
        .replace("eval_seeds = 1", "eval_seeds = 2");
    std::fs::write(&plan, more).unwrap();
    let o = experiment(&plan, &again, &[]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("packed run") && err.contains("no weights"),
        "{err}"
    );

    browser_check(&out);
    let _ = std::fs::remove_dir_all(&d);
}

/// Headless Chromium renders the page; its DOM has the tables and figures, and a screenshot is
/// taken. Without Chromium the check is skipped, except under CI (which installs it).
fn browser_check(out: &Path) {
    let Some(chromium) = ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find(|b| {
            std::process::Command::new(b)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
    else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install chromium for the report check"
        );
        eprintln!("chromium not found: the browser check of the report is skipped");
        return;
    };
    let url = format!(
        "file://{}",
        out.join("report.html").canonicalize().unwrap().display()
    );
    let profile = out.join("chromium-profile");
    let base = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
    ];
    let run = |extra: &[String]| {
        let o = std::process::Command::new(chromium)
            .args(base)
            .arg(format!("--user-data-dir={}", profile.display()))
            .args(extra)
            .arg(&url)
            .output()
            .expect("chromium runs");
        assert!(
            o.status.success(),
            "chromium: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        o
    };
    let dom = String::from_utf8(run(&["--dump-dom".into()]).stdout).unwrap();
    for id in ["fuel", "env_fuel", "case1", "ablation", "traffic"] {
        assert!(
            dom.contains(&format!("<table id=\"{id}\">")),
            "rendered DOM has table {id}"
        );
    }
    assert!(
        dom.matches("<svg").count() >= 4,
        "rendered DOM has the figures"
    );
    let shot = out.join("screenshot.png");
    run(&[
        format!("--screenshot={}", shot.display()),
        "--window-size=1100,2400".into(),
    ]);
    let png = std::fs::read(&shot).expect("a screenshot");
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 20_000,
        "a real screenshot ({} bytes)",
        png.len()
    );
}

#[test]
fn a_bad_plan_is_refused_with_the_file_and_the_field() {
    let d = tmp("bad");
    let plan = d.join("bad.toml");
    let refused = |text: &str| {
        std::fs::write(&plan, text).unwrap();
        let o = seaway(&[
            "experiment",
            "--config",
            plan.to_str().unwrap(),
            "--out",
            d.join("r").to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = refused("[agents]\nmethods = [\"crl\", \"sac\"]\n");
    assert!(e.contains("bad.toml") && e.contains("sac"), "{e}");
    let e = refused("[traffic]\nlanes = \"wide\"\n");
    assert!(
        e.contains("bad.toml") && e.contains("traffic.lanes") && e.contains("`wide`"),
        "{e}"
    );
    let e = refused("[fuel]\nvesels = 3\n");
    assert!(
        e.contains("bad.toml") && e.contains("vesels") && e.contains("line 2"),
        "{e}"
    );
    // Values that would fail stages later, after the work before them, fail at once.
    for (text, want) in [
        (
            "[fuel]\ndays = 0.01\n",
            "fuel.days: 0.01 is less than one hour",
        ),
        ("[agents]\nenvs = 0\n", "agents.envs: at least 1"),
        ("[traffic]\nsampler_steps = 0\n", "traffic.sampler_steps"),
        ("[traffic]\nhours = 1e9\n", "at most 8784 hours"),
    ] {
        let e = refused(text);
        assert!(e.contains("bad.toml") && e.contains(want), "{text}: {e}");
        assert!(!d.join("r").exists(), "{text}: nothing started");
    }
    let _ = std::fs::remove_dir_all(&d);
}
