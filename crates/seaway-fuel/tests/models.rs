//! Saved models predict the same values bit for bit; foreign or truncated files are refused;
//! every kind learns the generated records far better than the mean.

use seaway_fuel::eval::{metrics, split, split_by_vessel_and_time, SplitKind};
use seaway_fuel::features::{FeatureEncoder, FeatureMode, FuelInput};
use seaway_fuel::models::{FuelModel, ModelError, ModelKind, ModelParams, TrainedModel};
use seaway_fuel::synth::{generate_fleet, FleetConfig};
use seaway_fuel::Record;

fn fleet() -> Vec<Record> {
    generate_fleet(&FleetConfig {
        vessels: 150,
        days: 6.0,
        seed: 5,
        ..Default::default()
    })
}

fn small_params() -> ModelParams {
    ModelParams {
        trees: 60,
        early_stopping_rounds: 0,
        epochs: 5,
        max_rows_dense: 8_000,
        svr_features: 128,
        svr_gamma: 0.005,
        ..ModelParams::default()
    }
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("seaway-fuel-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn every_kind_learns_and_round_trips_bit_for_bit() {
    let recs = fleet();
    let split = split_by_vessel_and_time(&recs, 0);
    let enc = FeatureEncoder::new(FeatureMode::Paper);
    let pick = |idx: &[usize]| -> (Vec<f32>, Vec<f64>) {
        let rows: Vec<Record> = idx.iter().map(|&i| recs[i].clone()).collect();
        (
            enc.encode_records(&rows),
            rows.iter().map(|r| r.fcr_mt_per_h).collect(),
        )
    };
    let (x, y) = pick(&split.train);
    let (vx, vy) = pick(&split.valid);
    let (tx, ty) = pick(&split.test);
    let dir = tmp("roundtrip");
    for kind in ModelKind::ALL {
        let m = TrainedModel::fit(kind, enc, &small_params(), &x, &y, Some((&vx, &vy))).unwrap();
        let pred = m.predict_matrix(&tx);
        let r2 = metrics(&pred, &ty).r2;
        println!("{}: R² {r2:.3}", kind.name());
        let floor = if kind == ModelKind::Svr { 0.3 } else { 0.5 };
        assert!(r2 > floor, "{} reaches only R² {r2:.3}", kind.name());
        let path = dir.join(format!("{}.json", kind.name()));
        m.save(&path).unwrap();
        let back = TrainedModel::load(&path).unwrap();
        // The same model under another feature set's encoder is refused, by name.
        let text = std::fs::read_to_string(&path).unwrap();
        let swapped = ["\"mode\":\"paper\"", "\"mode\":\"Paper\""]
            .iter()
            .find(|m| text.contains(**m))
            .map(|m| text.replacen(m, &m.replace("aper", "hysics"), 1))
            .expect("the file names its encoder");
        let other = dir.join(format!("{}-physics.json", kind.name()));
        std::fs::write(&other, swapped).unwrap();
        let e = TrainedModel::load(&other).err().expect("refused");
        assert!(
            e.to_string().contains("another feature set")
                && e.to_string()
                    .contains(&format!("{}-physics.json", kind.name())),
            "{e}"
        );
        let again = back.predict_matrix(&tx);
        assert!(
            pred.iter()
                .zip(&again)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{} changed on reload",
            kind.name()
        );
        // The environment's path: one input, encoded on the spot.
        let one = FuelInput::from(&recs[split.test[0]]);
        assert_eq!(back.predict_one(&one).to_bits(), pred[0].to_bits());
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn foreign_truncated_and_future_files_are_refused() {
    let recs = fleet();
    let enc = FeatureEncoder::new(FeatureMode::Physics);
    let x = enc.encode_records(&recs);
    let y: Vec<f64> = recs.iter().map(|r| r.fcr_mt_per_h).collect();
    let m = TrainedModel::fit(
        ModelKind::Gbdt,
        enc,
        &ModelParams {
            trees: 10,
            ..ModelParams::default()
        },
        &x,
        &y,
        None,
    )
    .unwrap()
    .with_record_interval_h(24.0);
    // Settings that would fit nothing (no rounds, no epochs, no columns) are refused, and a
    // booster's own refusal is said once (no source to print again under it).
    let fit = |kind, p: ModelParams| {
        TrainedModel::fit(
            kind,
            FeatureEncoder::new(FeatureMode::Physics),
            &p,
            &x,
            &y,
            None,
        )
        .err()
        .expect("refused")
    };
    let d = ModelParams::default;
    for (kind, p, want) in [
        (
            ModelKind::Lgbm,
            ModelParams { trees: 0, ..d() },
            "trees (boosting rounds) must be at least 1",
        ),
        (
            ModelKind::Gbdt,
            ModelParams {
                colsample: 0.0,
                ..d()
            },
            "colsample must be in (0, 1]",
        ),
        (
            ModelKind::Mlp,
            ModelParams { epochs: 0, ..d() },
            "epochs and max_rows_dense must be at least 1",
        ),
        (
            ModelKind::Gbdt,
            ModelParams {
                lambda: -1.0,
                ..d()
            },
            "training: invalid parameter `lambda`",
        ),
    ] {
        let e = fit(kind, p);
        assert!(e.to_string().contains(want), "{kind:?}: {e}");
        assert!(
            std::error::Error::source(&e).is_none(),
            "{kind:?}: said twice"
        );
    }
    let dir = tmp("refuse");
    let path = dir.join("m.json");
    m.save(&path).unwrap();
    // The records' interval travels with the model (the environment scales its step to it).
    assert_eq!(TrainedModel::load(&path).unwrap().record_interval_h(), 24.0);
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(
        dir.join("interval.json"),
        text.replacen(
            "\"record_interval_h\":24.0",
            "\"record_interval_h\":-1.0",
            1,
        ),
    )
    .unwrap();
    let e = TrainedModel::load(&dir.join("interval.json"))
        .err()
        .unwrap();
    assert!(
        e.to_string().contains("interval.json") && e.to_string().contains("record_interval_h"),
        "{e}"
    );
    std::fs::write(dir.join("cut.json"), &text[..text.len() / 2]).unwrap();
    let e = TrainedModel::load(&dir.join("cut.json")).err().unwrap();
    assert!(
        matches!(e, ModelError::Format { .. }) && e.to_string().contains("cut.json"),
        "{e}"
    );
    std::fs::write(
        dir.join("v9.json"),
        text.replacen("\"version\":1", "\"version\":9", 1),
    )
    .unwrap();
    let e = TrainedModel::load(&dir.join("v9.json")).err().unwrap();
    assert!(e.to_string().contains("version 9 is not supported"), "{e}");
    std::fs::write(dir.join("other.json"), "{\"hello\": 1}").unwrap();
    assert!(matches!(
        TrainedModel::load(&dir.join("other.json")).err().unwrap(),
        ModelError::Format { .. }
    ));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn generation_is_deterministic_and_split_has_no_shared_vessel() {
    let a = fleet();
    assert_eq!(a, fleet());
    let s = split_by_vessel_and_time(&a, 3);
    let train: std::collections::HashSet<u32> = s
        .train
        .iter()
        .chain(&s.valid)
        .map(|&i| a[i].vessel_id)
        .collect();
    assert!(s.test.iter().all(|&i| !train.contains(&a[i].vessel_id)));
    let cut = s.test.iter().map(|&i| a[i].time_ms).min().unwrap();
    assert!(s.train.iter().all(|&i| a[i].time_ms < cut));
    // The four fuels add up to the rate.
    let r = a
        .iter()
        .find(|r| r.mode == Some(seaway_fuel::records::Mode::Sea))
        .unwrap();
    let sum = r.hfo_t.unwrap() + r.lsfo_t.unwrap() + r.do_t.unwrap() + r.lsgo_t.unwrap();
    assert!((sum - r.fcr_mt_per_h).abs() < 1e-9 * r.fcr_mt_per_h.max(1.0));
}

/// Every split keeps each vessel-day on one side and uses every row at most once; the random
/// vessel-day split is seeded and near its 70/10/20 shares; `later` cuts on day boundaries.
#[test]
fn every_split_keeps_vessel_days_apart() {
    let a = fleet();
    let day = |r: &Record| (r.vessel_id, r.time_ms.div_euclid(86_400_000));
    for kind in [SplitKind::VesselDay, SplitKind::Later, SplitKind::Unseen] {
        let s = split(&a, kind, 7);
        let side = |idx: &[usize]| -> std::collections::HashSet<(u32, i64)> {
            idx.iter().map(|&i| day(&a[i])).collect()
        };
        let (tr, va, te) = (side(&s.train), side(&s.valid), side(&s.test));
        assert!(
            tr.is_disjoint(&te) && va.is_disjoint(&te) && tr.is_disjoint(&va),
            "{kind:?}"
        );
        let mut all: Vec<usize> = s
            .train
            .iter()
            .chain(&s.valid)
            .chain(&s.test)
            .copied()
            .collect();
        let n = all.len();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), n, "{kind:?}: a row on two sides");
        assert!(!s.train.is_empty() && !s.valid.is_empty() && !s.test.is_empty());
        assert_eq!(SplitKind::parse(kind.name()), Some(kind));
    }
    let s = split(&a, SplitKind::VesselDay, 7);
    assert_eq!(s.test, split(&a, SplitKind::VesselDay, 7).test);
    assert_ne!(s.test, split(&a, SplitKind::VesselDay, 8).test);
    let share = s.test.len() as f64 / a.len() as f64;
    assert!((share - 0.2).abs() < 0.04, "test share {share}");
    // The test vessels are the training vessels: the fleet predicts its own ships (with six
    // days each, a vessel may lack test days, and rarely training days).
    let vessels = |idx: &[usize]| -> std::collections::HashSet<u32> {
        idx.iter().map(|&i| a[i].vessel_id).collect()
    };
    let (tr, te) = (vessels(&s.train), vessels(&s.test));
    assert!(
        te.len() * 10 >= tr.len() * 6,
        "{} test vessels of {}",
        te.len(),
        tr.len()
    );
    assert!(te.iter().filter(|v| tr.contains(v)).count() * 100 >= te.len() * 98);
    let l = split(&a, SplitKind::Later, 0);
    let first_test = l.test.iter().map(|&i| a[i].time_ms).min().unwrap();
    assert_eq!(first_test.rem_euclid(86_400_000), 0);
    assert!(l
        .train
        .iter()
        .chain(&l.valid)
        .all(|&i| a[i].time_ms < first_test));
    assert_eq!(l.train.len() + l.valid.len() + l.test.len(), a.len());
}

/// A model trained by XGBoost 3.2 (8 trees of depth 3 on the paper's 86 features, saved with
/// `booster.save_model`) predicts here what XGBoost predicted for the same 20 rows.
#[test]
fn xgboost_json_models_predict_as_xgboost_does() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let m = TrainedModel::from_xgboost_json(
        &dir.join("xgboost_8x3.json"),
        FeatureEncoder::new(FeatureMode::Paper),
    )
    .unwrap();
    let expected: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("xgboost_8x3_expected.json")).unwrap(),
    )
    .unwrap();
    let rows: Vec<f32> = expected["rows"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap() as f32)
        })
        .collect();
    let got = m.predict_matrix(&rows);
    let want: Vec<f64> = expected["predictions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(got.len(), 20);
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 1e-5, "seaway {g} xgboost {w}");
    }
}
