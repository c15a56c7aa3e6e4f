//! `seaway fuel …` as a user runs it.

mod common;
use common::{ok_json, refused, seaway};

#[test]
fn synth_train_eval_predict_compare() {
    let d = std::env::temp_dir().join(format!("seaway-fuel-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let p = |n: &str| d.join(n).display().to_string();
    let s = ok_json(&seaway(&[
        "fuel",
        "synth",
        "--vessels",
        "60",
        "--days",
        "4",
        "--seed",
        "2",
        "--out",
        &p("r.csv"),
        "--json",
    ]));
    assert_eq!(s["rows"], 60 * 4 * 24);
    assert!(
        d.join("r.config.json").exists(),
        "the resolved config lies beside the records"
    );
    let header = std::fs::read_to_string(d.join("r.csv"))
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    for c in [
        "vessel_id",
        "timestamp",
        "lat",
        "lon",
        "distance_nm",
        "sog_kn",
        "stw_kn",
        "loa_m",
        "beam_m",
        "gt",
        "ship_type",
        "fcr_mt_per_h",
    ] {
        assert!(
            header.split(',').any(|h| h == c),
            "column {c} missing from {header}"
        );
    }
    let t = ok_json(&seaway(&[
        "fuel",
        "train",
        "--data",
        &p("r.csv"),
        "--model",
        "gbdt",
        "--trees",
        "40",
        "--out",
        &p("m.json"),
        "--json",
    ]));
    assert_eq!(t["model"], "gbdt");
    let e = ok_json(&seaway(&[
        "fuel",
        "eval",
        "--model",
        &p("m.json"),
        "--data",
        &p("r.csv"),
        "--json",
    ]));
    for k in ["mae", "rmse", "r2"] {
        assert!(e[k].is_number(), "{k} in {e}");
    }
    assert!(e["r2"].as_f64().unwrap() > 0.5);
    let predict = [
        "fuel",
        "predict",
        "--model",
        &p("m.json"),
        "--data",
        &p("r.csv"),
    ];
    let o = seaway(&predict);
    assert!(o.status.success());
    let printed = String::from_utf8(o.stdout).unwrap();
    assert_eq!(printed.lines().count(), 60 * 4 * 24 + 1);
    // With --out the same rows go to the file, and stderr says where.
    let o = seaway(&[&predict[..], &["--out", &p("pred.csv")]].concat());
    assert!(o.status.success() && o.stdout.is_empty());
    assert_eq!(
        std::fs::read_to_string(d.join("pred.csv")).unwrap(),
        printed
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("(5760 predictions)"));
    let c = ok_json(&seaway(&[
        "fuel",
        "compare",
        "--data",
        &p("r.csv"),
        "--no-tune",
        "--trees",
        "20",
        "--forest-trees",
        "10",
        "--epochs",
        "2",
        "--max-rows-dense",
        "3000",
        "--json",
    ]));
    let names: Vec<&str> = c["models"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["svr", "mlp", "et", "lgbm", "rf", "gbdt"]);
    for m in c["models"].as_array().unwrap() {
        for k in ["mae", "rmse", "r2", "fit_s", "predict_s"] {
            assert!(m[k].is_number(), "{k} missing in {m}");
        }
    }
    // The default split draws vessel-days; `--split unseen` holds out whole vessels, and an
    // unknown split is refused with the choices.
    assert_eq!(c["split"]["by"], "vessel-day");
    let u = ok_json(&seaway(&[
        "fuel",
        "compare",
        "--data",
        &p("r.csv"),
        "--models",
        "gbdt",
        "--no-tune",
        "--trees",
        "10",
        "--split",
        "unseen",
        "--json",
    ]));
    assert_eq!(u["split"]["by"], "unseen");
    assert!(u["split"]["test"].as_u64().unwrap() < c["split"]["test"].as_u64().unwrap());
    let o = seaway(&[
        "fuel",
        "compare",
        "--data",
        &p("r.csv"),
        "--split",
        "random",
    ]);
    assert_ne!(o.status.code(), Some(0));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("vessel-day, later, unseen"), "{err}");
    // Less than an hour of hourly records is refused, not written as an empty file.
    let err = refused(&["fuel", "synth", "--days", "0.01", "--out", &p("none.csv")]);
    assert!(err.contains("less than one hour"), "{err}");
    assert!(!d.join("none.csv").exists());
    // No splits at all, and an unknown model in the list, are refused by their flags.
    for (flag, value, want) in [
        ("--repeats", "0", "--repeats must be at least 1"),
        ("--models", "gbdt,xgb", "--models: `xgb` is not one of gbdt"),
    ] {
        let err = refused(&["fuel", "compare", "--data", &p("r.csv"), flag, value]);
        assert!(err.contains(want), "{err}");
    }
    // Bad input: the error names the file, the line and the column.
    let text = std::fs::read_to_string(d.join("r.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[3] = lines[3]
        .replacen(",bulk_carrier,", ",boat,", 1)
        .replacen("Z,", "Z,x", 1);
    std::fs::write(d.join("bad.csv"), lines.join("\n")).unwrap();
    let o = seaway(&[
        "fuel",
        "eval",
        "--model",
        &p("m.json"),
        "--data",
        &p("bad.csv"),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("bad.csv: line 4, column `lat`"), "{err}");
    std::fs::remove_dir_all(d).unwrap();
}
