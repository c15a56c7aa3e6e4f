//! The commands as a user runs them: flags, `--json` keys, exit codes, files.

mod common;
use common::{ok_json as json, refused, seaway};

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn data(name: &str) -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/ais")
        .join(name);
    assert!(p.exists(), "missing real data {}", p.display());
    p.display().to_string()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("seaway-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn import_json_summary_and_stats_agree() {
    let d = tmp("import");
    let out = d.join("tracks.parquet");
    let s = json(&seaway(&[
        "ais",
        "import",
        &data("dma_stream_2010-06-11.nmea"),
        "--out",
        out.to_str().unwrap(),
        "--interval",
        "10s",
        "--json",
    ]));
    for k in [
        "lines",
        "sentences",
        "messages",
        "rejected",
        "vessels",
        "tracks",
        "points",
    ] {
        assert!(s.get(k).is_some(), "key {k} missing from {s}");
    }
    assert!(s["messages"].is_object() && s["rejected"].is_object());
    assert_eq!(s["lines"], 8551);
    assert_eq!(s["sentences"], 4500);
    let st = json(&seaway(&["ais", "stats", out.to_str().unwrap(), "--json"]));
    for k in [
        "lines",
        "sentences",
        "messages",
        "rejected",
        "vessels",
        "tracks",
        "points",
        "time_start",
        "bbox_deg",
    ] {
        assert_eq!(st[k], s[k], "stats and import disagree on {k}");
    }
    let text = seaway(&["ais", "stats", out.to_str().unwrap()]);
    let text = String::from_utf8(text.stdout).unwrap();
    assert!(text.contains("sentences         4500"), "{text}");
    std::fs::remove_dir_all(d).unwrap();
}

/// `dma_ais250.nmea` has position reports but no receive times (no tag blocks, no `$PGHP`):
/// the import says so and names the flag that gives them a clock, and with it imports.
#[test]
fn an_untimed_log_says_why_and_imports_with_a_start_time() {
    let d = tmp("untimed");
    let out = d.join("t.parquet");
    let log = data("dma_ais250.nmea");
    let err = refused(&["ais", "import", &log, "--out", out.to_str().unwrap()]);
    assert!(
        err.contains("carry no receive time") && err.contains("--untimed-start"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
    let s = json(&seaway(&[
        "ais",
        "import",
        &log,
        "--untimed-start",
        "2010-06-11T12:00:00Z",
        "--untimed-interval",
        "2s",
        "--interval",
        "10s",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]));
    assert!(s["fixes"].as_u64().unwrap() > 0, "{s}");
    assert!(s["rejected"].get("no_timestamp").is_none(), "{s}");
    let t0 = s["time_start"].as_str().unwrap();
    assert!(t0.starts_with("2010-06-11T12:0"), "{t0}");
    assert!(out.exists());
    // A start that is not a time is refused, naming the flag.
    let err = refused(&[
        "ais",
        "import",
        &log,
        "--untimed-start",
        "noon",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(err.contains("--untimed-start"), "{err}");
}

#[test]
fn decode_prints_gpsd_json_lines() {
    let o = seaway(&["ais", "decode", &data("gpsd_sample.aivdm"), "--quiet"]);
    assert!(o.status.success());
    let lines: Vec<Value> = String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // gpsd prints 97 objects; seaway prints type 24 parts A and B separately (two pairs plus
    // three unpaired parts gpsd swallows).
    assert!(lines.len() >= 97, "{}", lines.len());
    let first = &lines[0];
    assert_eq!(first["type"], 1);
    assert_eq!(first["mmsi"], 371_798_000);
    assert_eq!(first["speed"], 12.3);
    assert_eq!(first["course"], 224.0);
}

#[test]
fn a_missing_file_is_a_clear_error() {
    let o = seaway(&[
        "ais",
        "import",
        "/no/such/file.nmea",
        "--out",
        "/tmp/never.parquet",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("/no/such/file.nmea"), "{err}");
    assert!(!err.contains("panicked"));
    let o = seaway(&[
        "ais",
        "import",
        &data("dma_ais250.nmea"),
        "--out",
        "/tmp/x.parquet",
        "--interval",
        "ten",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8(o.stderr).unwrap().contains("--interval"));
    // A file with no readable record at all is an error, not an empty tracks file.
    let d = tmp("unreadable");
    let junk = d.join("junk.csv");
    std::fs::write(
        &junk,
        [0xffu8, 0xfe, 0x00, 0x81, b'\n', 0x9c, 0x00].repeat(50),
    )
    .unwrap();
    let out = d.join("t.parquet");
    let err = refused(&[
        "ais",
        "import",
        junk.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        err.contains("no position reports could be read from 1 file(s)")
            && err.contains("junk.csv"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
    // An output that cannot be made says why, once (the cause is in the message already).
    let err = refused(&[
        "ais",
        "synth",
        "--vessels",
        "2",
        "--hours",
        "1",
        "--out",
        junk.join("t.parquet").to_str().unwrap(),
    ]);
    let file_in_the_way = format!("{} is a file, not a folder", junk.display());
    assert!(
        err.contains("cannot create the folder") && err.contains(&file_in_the_way),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    // The same for a run folder.
    let run = junk.join("run");
    let err = refused(&["train", "--episodes", "1", "--out", run.to_str().unwrap()]);
    assert!(err.contains(&file_in_the_way), "{err}");
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn custom_csv_through_a_column_map_file() {
    let d = tmp("colmap");
    let csv = d.join("mine.csv");
    let mut rows = String::from("ts;id;y;x;knots\n");
    for m in 0..30 {
        rows.push_str(&format!(
            "2024-02-08T00:{m:02}:00Z;417000001;5.6;{:.5};12.0\n",
            80.0 + m as f64 * 0.00335
        ));
    }
    std::fs::write(&csv, rows.replace(';', ",")).unwrap();
    std::fs::write(
        d.join("map.toml"),
        "time = \"ts\"\nmmsi = \"id\"\nlat = \"y\"\nlon = \"x\"\nsog = \"knots\"\n",
    )
    .unwrap();
    let out = d.join("t.parquet");
    let s = json(&seaway(&[
        "ais",
        "import",
        csv.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--interval",
        "5m",
        "--columns-file",
        d.join("map.toml").to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(s["tracks"], 1);
    assert_eq!(s["points"], 6);
    assert_eq!(s["files"][0]["format"], "mapped");
    let (tracks, _) = seaway_ais::tracks::read_tracks(&out).unwrap();
    assert!((tracks[0].points[1].sog_kn - 12.0).abs() < 1e-9);
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn synth_is_deterministic() {
    let d = tmp("synth");
    let a = d.join("a.parquet");
    let b = d.join("b.parquet");
    for p in [&a, &b] {
        let s = json(&seaway(&[
            "ais",
            "synth",
            "--vessels",
            "40",
            "--hours",
            "6",
            "--seed",
            "3",
            "--out",
            p.to_str().unwrap(),
            "--json",
        ]));
        assert!(s["tracks"].as_u64().unwrap() >= 40);
    }
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        "same seed, same bytes"
    );
    std::fs::remove_dir_all(d).unwrap();
}

/// Kills an import part-way: the output must be absent or complete, never half-written.
#[test]
fn an_interrupted_import_leaves_no_half_written_output() {
    let d = tmp("kill");
    let big = d.join("big.nmea");
    let one = std::fs::read(data("dma_stream_2010-06-11.nmea")).unwrap();
    std::fs::write(&big, one.repeat(150)).unwrap();
    let out = d.join("out.parquet");
    for delay_ms in [30u64, 120, 300] {
        let _ = std::fs::remove_file(&out);
        let mut child = Command::new(env!("CARGO_BIN_EXE_seaway"))
            .args([
                "ais",
                "import",
                big.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--interval",
                "10s",
            ])
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = child.kill();
        let _ = child.wait();
        assert_complete_or_absent(&out);
    }
    std::fs::remove_dir_all(d).unwrap();
}

fn assert_complete_or_absent(p: &Path) {
    if p.exists() {
        seaway_ais::tracks::read_tracks(p).expect("a file that exists is complete");
    }
}

/// `seaway env replay` plays a file of actions from a reset: one JSON line per step, the same
/// for the same seed, the metrics last; a malformed action names its line, and a NaN action is
/// refused by the environment's interface.
#[test]
fn a_replay_prints_every_step_and_refuses_bad_actions() {
    let d = tmp("replay");
    let acts = d.join("a.csv");
    std::fs::write(&acts, "dpsi_deg,stw_kn\n0,10\n5,12\n-3,11\n").unwrap();
    let run = |seed: &str| {
        let o = seaway(&[
            "env",
            "replay",
            "--seed",
            seed,
            "--actions",
            acts.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let out = run("3");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 5, "the reset, three steps, the metrics");
    for (k, l) in lines[..4].iter().enumerate() {
        assert_eq!(l["step"], k as u64);
        assert_eq!(l["state"].as_array().unwrap().len(), 9);
        assert!(l["image_crc32"].is_u64());
    }
    assert!(lines[1]["reward"].as_f64().unwrap() != 0.0);
    assert_eq!(lines[4]["metrics"]["steps"], 3);
    assert_eq!(run("3"), out, "the same seed replays the same episode");
    std::fs::write(&acts, "0,10\n1,x\n").unwrap();
    let err = refused(&["env", "replay", "--actions", acts.to_str().unwrap()]);
    assert!(err.contains("line 2"), "{err}");
    std::fs::write(&acts, "0,NaN\n").unwrap();
    let err = refused(&["env", "replay", "--actions", acts.to_str().unwrap()]);
    assert!(err.contains("must be finite"), "{err}");
    std::fs::remove_dir_all(d).unwrap();
}
