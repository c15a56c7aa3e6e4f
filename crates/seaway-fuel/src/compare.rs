//! The paper's Table 1 on a set of records: every model of a list fitted on the training split
//! (each model's capacity chosen on the validation split unless told otherwise), scored on the
//! test split, over several splits, for each feature set; what `seaway fuel compare` prints
//! and the experiment's fuel stage tabulates.

use crate::depth_limited::DepthLimited;
use crate::eval::{metrics, split, Split, SplitKind};
use crate::features::{FeatureEncoder, FeatureMode};
use crate::models::FOREST_LAMBDA;
use crate::models::{tuning_grid, ModelError, ModelKind, ModelParams, Payload, TrainedModel};
use crate::records::Record;
use rayon::prelude::*;
use seaway_core::stats::mean_std;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What to compare, and how.
#[derive(Debug, Clone)]
pub struct CompareSettings {
    pub models: Vec<ModelKind>,
    /// The hyperparameters (the seed of the first split among them).
    pub params: ModelParams,
    /// Feature sets, each giving its own table.
    pub modes: Vec<FeatureMode>,
    /// Choose each model's capacity on the validation split (four settings each); else use
    /// `params` as they are.
    pub tune: bool,
    /// Splits, with seeds `params.seed`, `params.seed + 1`, …
    pub repeats: usize,
    pub split: SplitKind,
    /// Write the first split's encoded matrices as CSV under this folder.
    pub export_split: Option<PathBuf>,
}

/// Why a comparison could not be made.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("--repeats must be at least 1")]
    NoRepeats,
    #[error(
        "{data}: too few vessels or too short a span for the `{split}` split (train {train}, validation {valid}, test {test} rows)"
    )]
    TooSmall {
        data: String,
        split: &'static str,
        train: usize,
        valid: usize,
        test: usize,
    },
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// One model's row: means over the splits (one split: the values) and standard deviations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareRow {
    pub name: String,
    pub mae: f64,
    pub rmse: f64,
    pub r2: f64,
    pub fit_s: f64,
    pub predict_s: f64,
    /// Standard deviations over the splits (0 for one).
    pub mae_std: f64,
    pub rmse_std: f64,
    pub r2_std: f64,
    /// The setting chosen on the validation split, per split (`given` without tuning).
    pub setting: String,
}

/// The sizes of the first split.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SplitSizes {
    pub by: String,
    pub repeats: usize,
    pub test: usize,
    pub train: usize,
    pub valid: usize,
}

/// The comparison: one table per feature set, in the order of `CompareSettings::modes`.
#[derive(Debug, Clone)]
pub struct Comparison {
    pub tables: Vec<(FeatureMode, Vec<CompareRow>)>,
    pub split: SplitSizes,
    pub params: ModelParams,
}

impl Comparison {
    /// As `fuel compare --json` prints it: `models` (paper features), `models_physics`,
    /// `split` and `params`.
    pub fn to_json(&self) -> serde_json::Value {
        let mut out = serde_json::Map::new();
        for (mode, rows) in &self.tables {
            out.insert(
                table_key(*mode).into(),
                serde_json::to_value(rows).expect("rows serialise"),
            );
        }
        out.insert(
            "split".into(),
            serde_json::to_value(&self.split).expect("sizes serialise"),
        );
        out.insert(
            "params".into(),
            serde_json::to_value(&self.params).expect("params serialise"),
        );
        serde_json::Value::Object(out)
    }
}

/// The `--json` key of a feature set's table.
fn table_key(mode: FeatureMode) -> &'static str {
    match mode {
        FeatureMode::Paper => "models",
        FeatureMode::Physics => "models_physics",
    }
}

/// One model's score on one split, as it is made (for progress lines).
#[derive(Debug, Clone)]
pub struct Score {
    pub repeat: usize,
    pub model: ModelKind,
    pub mode: FeatureMode,
    pub r2: f64,
    pub setting: String,
    pub fit_s: f64,
}

/// Targets (t/h) of the rows `idx`.
pub fn targets(recs: &[Record], idx: &[usize]) -> Vec<f64> {
    idx.iter().map(|&i| recs[i].fcr_mt_per_h).collect()
}

/// The encoded feature matrix (row-major) of the rows `idx`.
pub fn matrix(enc: &FeatureEncoder, recs: &[Record], idx: &[usize]) -> Vec<f32> {
    let rows: Vec<Record> = idx.iter().map(|&i| recs[i].clone()).collect();
    enc.encode_records(&rows)
}

/// One model's scores on one split.
#[derive(Clone)]
struct RepeatScore {
    mae: f64,
    rmse: f64,
    r2: f64,
    fit_s: f64,
    predict_s: f64,
    setting: String,
}

/// Compares `s.models` on `recs` (read from `data`, named in errors); `on_score` hears of each
/// model's score on each split as it is made.
pub fn compare(
    recs: &[Record],
    data: &Path,
    s: &CompareSettings,
    on_score: &mut dyn FnMut(&Score),
) -> Result<Comparison, CompareError> {
    if s.repeats == 0 {
        return Err(CompareError::NoRepeats);
    }
    let splits = make_splits(recs, data, s)?;
    let mut tables = Vec::new();
    for &mode in &s.modes {
        let enc = FeatureEncoder::new(mode);
        // Per kind: the scores of each split.
        let mut runs: Vec<Vec<RepeatScore>> = vec![Vec::new(); s.models.len()];
        for (r, split) in splits.iter().enumerate() {
            let scores = score_split(recs, &enc, split, s, r, on_score)?;
            for (run, score) in runs.iter_mut().zip(scores) {
                run.push(score);
            }
        }
        let rows = s
            .models
            .iter()
            .zip(&runs)
            .map(|(k, v)| row(*k, v))
            .collect();
        tables.push((mode, rows));
    }
    let s0 = &splits[0];
    Ok(Comparison {
        tables,
        split: SplitSizes {
            by: s.split.name().into(),
            repeats: s.repeats,
            test: s0.test.len(),
            train: s0.train.len(),
            valid: s0.valid.len(),
        },
        params: s.params.clone(),
    })
}

/// The `repeats` splits, each refused when one of its parts is empty.
fn make_splits(
    recs: &[Record],
    data: &Path,
    s: &CompareSettings,
) -> Result<Vec<Split>, CompareError> {
    (0..s.repeats)
        .map(|r| {
            let sp = split(recs, s.split, s.params.seed + r as u64);
            if sp.train.is_empty() || sp.valid.is_empty() || sp.test.is_empty() {
                return Err(CompareError::TooSmall {
                    data: data.display().to_string(),
                    split: s.split.name(),
                    train: sp.train.len(),
                    valid: sp.valid.len(),
                    test: sp.test.len(),
                });
            }
            Ok(sp)
        })
        .collect()
}

/// Every model of `s` fitted (and tuned) on one split and scored on its test rows.
fn score_split(
    recs: &[Record],
    enc: &FeatureEncoder,
    split: &Split,
    s: &CompareSettings,
    repeat: usize,
    on_score: &mut dyn FnMut(&Score),
) -> Result<Vec<RepeatScore>, CompareError> {
    let rows = |idx: &[usize]| (matrix(enc, recs, idx), targets(recs, idx));
    let ((x, y), (vx, vy), (tx, ty)) = (rows(&split.train), rows(&split.valid), rows(&split.test));
    if let (Some(dir), 0) = (&s.export_split, repeat) {
        let sub = dir.join(match enc.mode {
            FeatureMode::Paper => "paper",
            FeatureMode::Physics => "physics",
        });
        for (name, m, t) in [("train", &x, &y), ("valid", &vx, &vy), ("test", &tx, &ty)] {
            export_csv(&sub.join(format!("{name}.csv")), enc, m, t)?;
        }
    }
    let mut out = Vec::new();
    for &k in &s.models {
        let grid = if s.tune {
            tuning_grid(k, &s.params)
        } else {
            vec![("given".to_string(), s.params.clone())]
        };
        let (setting, m, fit_s) = best_on_validation(k, enc, grid, (&x, &y), (&vx, &vy))?;
        let t = Instant::now();
        let pred = m.predict_matrix(&tx);
        let predict_s = t.elapsed().as_secs_f64();
        let mt = metrics(&pred, &ty);
        on_score(&Score {
            repeat,
            model: k,
            mode: enc.mode,
            r2: mt.r2,
            setting: setting.clone(),
            fit_s,
        });
        out.push(RepeatScore {
            mae: mt.mae,
            rmse: mt.rmse,
            r2: mt.r2,
            fit_s,
            predict_s,
            setting,
        });
    }
    Ok(out)
}

/// The setting of `grid` with the least validation RMSE: (setting, model, fit seconds).
fn best_on_validation(
    k: ModelKind,
    enc: &FeatureEncoder,
    grid: Vec<(String, ModelParams)>,
    (x, y): (&[f32], &[f64]),
    (vx, vy): (&[f32], &[f64]),
) -> Result<(String, TrainedModel, f64), CompareError> {
    if let Some(found) = forest_depth_on_validation(k, enc, &grid, (x, y), (vx, vy))? {
        return Ok(found);
    }
    every_setting_on_validation(k, enc, grid, (x, y), (vx, vy))
}

/// [`best_on_validation`] by fitting every setting.
fn every_setting_on_validation(
    k: ModelKind,
    enc: &FeatureEncoder,
    grid: Vec<(String, ModelParams)>,
    (x, y): (&[f32], &[f64]),
    (vx, vy): (&[f32], &[f64]),
) -> Result<(String, TrainedModel, f64), CompareError> {
    let mut best: Option<(f64, String, TrainedModel, f64)> = None;
    for (setting, p) in grid {
        let t = Instant::now();
        let m = TrainedModel::fit(k, *enc, &p, x, y, Some((vx, vy)))?;
        let fit_s = t.elapsed().as_secs_f64();
        let v_rmse = if vy.is_empty() {
            0.0
        } else {
            metrics(&m.predict_matrix(vx), vy).rmse
        };
        if best.as_ref().is_none_or(|b| v_rmse < b.0) {
            best = Some((v_rmse, setting, m, fit_s));
        }
    }
    let (_, setting, m, fit_s) = best.expect("a grid has at least one setting");
    Ok((setting, m, fit_s))
}

/// [`best_on_validation`] for a forest grid whose settings differ in `forest_depth` alone:
/// the deepest forest fitted once and every shallower setting scored on it cut to its depth
/// ([`DepthLimited`]: the forest that setting grows, leaf weights to float rounding); a
/// shallower winner is then fitted for itself, so its model, scores and fit time are its own.
/// `None` for any other grid.
fn forest_depth_on_validation(
    k: ModelKind,
    enc: &FeatureEncoder,
    grid: &[(String, ModelParams)],
    (x, y): (&[f32], &[f64]),
    (vx, vy): (&[f32], &[f64]),
) -> Result<Option<(String, TrainedModel, f64)>, CompareError> {
    let depth_only = |p: &ModelParams| ModelParams {
        forest_depth: 0,
        ..p.clone()
    };
    let same_but_depth = grid
        .windows(2)
        .all(|w| depth_only(&w[0].1) == depth_only(&w[1].1));
    if !matches!(k, ModelKind::Rf | ModelKind::Et) || grid.len() < 2 || !same_but_depth {
        return Ok(None);
    }
    let deepest = (0..grid.len())
        .max_by_key(|&i| (grid[i].1.forest_depth, usize::MAX - i))
        .expect("two settings at least");
    let fit = |p: &ModelParams| -> Result<(TrainedModel, f64), CompareError> {
        let t = Instant::now();
        let m = TrainedModel::fit(k, *enc, p, x, y, Some((vx, vy)))?;
        Ok((m, t.elapsed().as_secs_f64()))
    };
    let (deep, deep_s) = fit(&grid[deepest].1)?;
    let Payload::Boost(boosted) = &deep.payload else {
        unreachable!("a forest is a tree model")
    };
    // The validation RMSE of each setting, in grid order; the first of the least wins, as in
    // `best_on_validation`.
    let mut best: Option<(f64, usize)> = None;
    for (i, (_, p)) in grid.iter().enumerate() {
        let v_rmse = if vy.is_empty() {
            0.0
        } else if i == deepest {
            metrics(&deep.predict_matrix(vx), vy).rmse
        } else {
            let Some(cut) = DepthLimited::new(&boosted.model, p.forest_depth, FOREST_LAMBDA) else {
                return Ok(None);
            };
            let pred: Vec<f64> = vx
                .par_chunks(enc.dim())
                .map(|r| f64::from(cut.predict_row(r)).max(0.0))
                .collect();
            metrics(&pred, vy).rmse
        };
        if best.is_none_or(|b| v_rmse < b.0) {
            best = Some((v_rmse, i));
        }
    }
    let (_, i) = best.expect("two settings at least");
    let (m, fit_s) = if i == deepest {
        (deep, deep_s)
    } else {
        fit(&grid[i].1)?
    };
    Ok(Some((grid[i].0.clone(), m, fit_s)))
}

/// A model's row from its scores on every split.
fn row(k: ModelKind, v: &[RepeatScore]) -> CompareRow {
    let col = |f: &dyn Fn(&RepeatScore) -> f64| mean_std(&v.iter().map(f).collect::<Vec<_>>());
    let (mae, mae_std) = col(&|r| r.mae);
    let (rmse, rmse_std) = col(&|r| r.rmse);
    let (r2, r2_std) = col(&|r| r.r2);
    CompareRow {
        name: k.name().into(),
        mae,
        rmse,
        r2,
        fit_s: col(&|r| r.fit_s).0,
        predict_s: col(&|r| r.predict_s).0,
        mae_std,
        rmse_std,
        r2_std,
        setting: v
            .iter()
            .map(|r| r.setting.clone())
            .collect::<Vec<_>>()
            .join(" "),
    }
}

/// The encoded rows with their target, as CSV with the encoder's column names.
fn export_csv(path: &Path, enc: &FeatureEncoder, x: &[f32], y: &[f64]) -> Result<(), CompareError> {
    let mut s = enc.names().join(",");
    s.push_str(",fcr_mt_per_h\n");
    for (row, t) in x.chunks(enc.dim()).zip(y) {
        for v in row {
            s.push_str(&format!("{v},"));
        }
        s.push_str(&format!("{t}\n"));
    }
    seaway_core::io::write_atomic(path, s.as_bytes()).map_err(|source| CompareError::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::encoded_fleet;

    /// Tuning a forest's depth from one deep fit picks the setting that fitting every depth
    /// picks, and gives the model that setting fits, whether the deepest wins or not.
    #[test]
    fn forest_depth_from_one_fit_picks_what_every_fit_picks() {
        let (recs, enc, _, _) = encoded_fleet(10, 30.0, 5);
        let sp = split(&recs, SplitKind::VesselDay, 1);
        let rows = |idx: &[usize]| (matrix(&enc, &recs, idx), targets(&recs, idx));
        let ((x, y), (vx, vy), (tx, _)) = (rows(&sp.train), rows(&sp.valid), rows(&sp.test));
        let mut deepest_won = Vec::new();
        for kind in [ModelKind::Rf, ModelKind::Et] {
            // Shallow grids lose to the deepest; a grid with a much deeper last setting (few
            // rows a leaf, overfitted) gives a shallower winner.
            for depths in [[2, 3, 5], [6, 9, 30]] {
                let base = ModelParams {
                    forest_trees: 16,
                    threads: 2,
                    ..ModelParams::default()
                };
                let grid: Vec<(String, ModelParams)> = depths
                    .iter()
                    .map(|&d| {
                        let p = ModelParams {
                            forest_depth: d,
                            ..base.clone()
                        };
                        (format!("depth={d}"), p)
                    })
                    .collect();
                let (s1, m1, _) =
                    forest_depth_on_validation(kind, &enc, &grid, (&x, &y), (&vx, &vy))
                        .unwrap()
                        .expect("a depth grid");
                let (s2, m2, _) =
                    every_setting_on_validation(kind, &enc, grid, (&x, &y), (&vx, &vy)).unwrap();
                assert_eq!(s1, s2, "{kind:?} {depths:?}");
                deepest_won.push(s1 == format!("depth={}", depths[2]));
                assert_eq!(m1.predict_matrix(&tx), m2.predict_matrix(&tx));
            }
        }
        assert!(deepest_won.contains(&true) && deepest_won.contains(&false));
        // Any other grid is left to fitting every setting.
        let grid = tuning_grid(ModelKind::Gbdt, &ModelParams::default());
        let got = forest_depth_on_validation(ModelKind::Gbdt, &enc, &grid, (&x, &y), (&vx, &vy));
        assert!(got.unwrap().is_none());
    }
}
