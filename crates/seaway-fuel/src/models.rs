//! Fuel-rate models: the paper's main model (XGBoost-style GBDT) and its comparison set.
//!
//! | kind | what | built on |
//! |---|---|---|
//! | `gbdt` | histogram GBDT, depth-wise growth, L2, shrinkage, early stopping on a validation split | hessboost |
//! | `lgbm` | the same with leaf-wise growth (LightGBM's) and a leaf budget | hessboost |
//! | `rf` | random forest: bagged deep trees on row and column samples, averaged | hessboost (one round of parallel trees, as XGBoost's RF mode) |
//! | `et` | extra trees: random thresholds, no bootstrap | hessboost (extra-trees splits) |
//! | `svr` | ε-insensitive support-vector regression with an RBF kernel, approximated by random Fourier features, trained by SGD | seaway |
//! | `mlp` | a two-layer ReLU perceptron, Adam, early stopping | seaway |
//!
//! A model file is JSON: `{"format": "seaway-fuel-model", "version": 1, "kind", "encoder",
//! "params", "payload"}`. Files of another version, or truncated, are refused with a message.

use crate::features::{FeatureEncoder, FuelInput};
use hessboost::config::{ExtraTrees, GrowPolicy};
use hessboost::prelude::*;

use crate::flat_forest::FlatForest;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::num::NonZeroUsize;
use std::path::Path;

pub const FORMAT: &str = "seaway-fuel-model";
pub const VERSION: u32 = 1;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    Gbdt,
    Lgbm,
    Rf,
    Et,
    Svr,
    Mlp,
}

impl ModelKind {
    pub const ALL: [ModelKind; 6] = [
        ModelKind::Svr,
        ModelKind::Mlp,
        ModelKind::Et,
        ModelKind::Lgbm,
        ModelKind::Rf,
        ModelKind::Gbdt,
    ];
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Gbdt => "gbdt",
            ModelKind::Lgbm => "lgbm",
            ModelKind::Rf => "rf",
            ModelKind::Et => "et",
            ModelKind::Svr => "svr",
            ModelKind::Mlp => "mlp",
        }
    }
    pub fn parse(s: &str) -> Option<ModelKind> {
        ModelKind::ALL.into_iter().find(|k| k.name() == s)
    }
}

/// Hyperparameters of every kind; each kind reads the fields it uses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelParams {
    /// Boosting rounds (gbdt, lgbm).
    pub trees: usize,
    /// Trees of the forests (rf, et).
    pub forest_trees: usize,
    /// Maximum depth (gbdt; rf and et use `forest_depth`).
    pub depth: usize,
    pub learning_rate: f64,
    /// L2 regularisation on leaf weights.
    pub lambda: f64,
    /// Histogram bins per feature.
    pub bins: usize,
    /// Leaf budget of the leaf-wise GBDT.
    pub leaves: usize,
    pub forest_depth: usize,
    /// Row and column (per tree) sampling of the GBDTs, and the minimum hessian sum of a leaf.
    pub subsample: f64,
    pub colsample: f64,
    pub min_child_weight: f64,
    /// Stop boosting when the validation RMSE has not improved for this many rounds (0: never).
    pub early_stopping_rounds: usize,
    /// Random Fourier features of the SVR's RBF kernel, its width γ (on standardised inputs)
    /// and its insensitivity ε (on the standardised target).
    pub svr_features: usize,
    pub svr_gamma: f64,
    pub svr_epsilon: f64,
    pub mlp_hidden: [usize; 2],
    pub epochs: usize,
    /// At most this many training rows for SVR and MLP (a random sample of the training set).
    pub max_rows_dense: usize,
    pub seed: u64,
    /// Worker threads (0: all cores).
    pub threads: usize,
}

impl Default for ModelParams {
    fn default() -> Self {
        Self {
            trees: 300,
            forest_trees: 100,
            depth: 6,
            learning_rate: 0.1,
            lambda: 1.0,
            bins: 256,
            leaves: 255,
            forest_depth: 14,
            subsample: 1.0,
            colsample: 1.0,
            min_child_weight: 1.0,
            early_stopping_rounds: 20,
            svr_features: 512,
            svr_gamma: 0.02,
            svr_epsilon: 0.05,
            mlp_hidden: [64, 32],
            epochs: 20,
            max_rows_dense: 100_000,
            seed: 0,
            threads: 0,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("training: {0}")]
    Boost(HessboostError),
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: not a seaway fuel model, or truncated: {msg}")]
    Format { path: String, msg: String },
    #[error(
        "{path}: model file version {found} is not supported; this seaway reads version {VERSION}"
    )]
    Version { path: String, found: u64 },
    #[error("{0}")]
    Invalid(String),
}

// Not `#[from]`: that would also make the booster's error the source, and every message
// would print twice ("training: X", then "caused by: X").
impl From<HessboostError> for ModelError {
    fn from(e: HessboostError) -> Self {
        ModelError::Boost(e)
    }
}

/// A model that predicts the fuel rate (t/h) of one interval: the trained models and the
/// physics formula alike.
pub trait FuelModel: Send + Sync {
    /// One prediction: the environment's case, one step of one ship.
    fn predict_one(&self, x: &FuelInput) -> f64;
    /// The interval of the records the model learned from, hours: [`FuelInput::distance_nm`]
    /// is the distance sailed over that long (at sea ≈ SOG × interval), so a caller whose own
    /// interval is another (the environment's 10-minute step) scales its distance to it.
    fn record_interval_h(&self) -> f64 {
        1.0
    }
    /// Many inputs.
    fn predict_many(&self, xs: &[FuelInput]) -> Vec<f64> {
        xs.iter().map(|x| self.predict_one(x)).collect()
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Standardizer {
    mean: Vec<f32>,
    inv_std: Vec<f32>,
}

impl Standardizer {
    fn fit(x: &[f32], d: usize) -> Self {
        let n = (x.len() / d).max(1) as f64;
        let mut mean = vec![0f64; d];
        let mut sq = vec![0f64; d];
        for row in x.chunks(d) {
            for j in 0..d {
                mean[j] += f64::from(row[j]);
                sq[j] += f64::from(row[j]) * f64::from(row[j]);
            }
        }
        let mean: Vec<f64> = mean.iter().map(|m| m / n).collect();
        let inv_std = (0..d).map(|j| {
            let var = sq[j] / n - mean[j] * mean[j];
            if var > 1e-12 {
                (1.0 / var.sqrt()) as f32
            } else {
                1.0
            }
        });
        Standardizer {
            mean: mean.iter().map(|m| *m as f32).collect(),
            inv_std: inv_std.collect(),
        }
    }
    fn apply(&self, row: &[f32], out: &mut [f32]) {
        for j in 0..row.len() {
            out[j] = (row[j] - self.mean[j]) * self.inv_std[j];
        }
    }
}

/// ε-SVR on random Fourier features `z(x) = sqrt(2/D) cos(Wx + b)`, `W ~ N(0, 2γ)`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SvrModel {
    scaler: Standardizer,
    w_rff: Vec<f32>,
    b_rff: Vec<f32>,
    coef: Vec<f32>,
    intercept: f32,
    y_mean: f64,
    y_std: f64,
}

impl SvrModel {
    fn features(&self, row: &[f32], xs: &mut [f32], z: &mut [f32]) {
        self.scaler.apply(row, xs);
        let d = xs.len();
        let k = (2.0 / z.len() as f32).sqrt();
        for (i, zi) in z.iter_mut().enumerate() {
            let w = &self.w_rff[i * d..(i + 1) * d];
            let dot: f32 = w.iter().zip(xs.iter()).map(|(a, b)| a * b).sum();
            *zi = k * (dot + self.b_rff[i]).cos();
        }
    }
    fn predict_row(&self, row: &[f32]) -> f64 {
        let mut xs = vec![0f32; row.len()];
        let mut z = vec![0f32; self.coef.len()];
        self.features(row, &mut xs, &mut z);
        let s: f32 = z.iter().zip(&self.coef).map(|(a, b)| a * b).sum::<f32>() + self.intercept;
        f64::from(s) * self.y_std + self.y_mean
    }

    fn fit(x: &[f32], y: &[f64], d: usize, p: &ModelParams) -> SvrModel {
        let mut rng = StdRng::seed_from_u64(p.seed ^ 0x0053_5652);
        let scaler = Standardizer::fit(x, d);
        let dd = p.svr_features;
        let normal = Normal::new(0.0, (2.0 * p.svr_gamma).sqrt()).unwrap();
        let w_rff: Vec<f32> = (0..dd * d)
            .map(|_| normal.sample(&mut rng) as f32)
            .collect();
        let b_rff: Vec<f32> = (0..dd)
            .map(|_| rng.random_range(0.0..std::f32::consts::TAU))
            .collect();
        let y_mean = y.iter().sum::<f64>() / y.len() as f64;
        let y_std = (y.iter().map(|v| (v - y_mean).powi(2)).sum::<f64>() / y.len() as f64)
            .sqrt()
            .max(1e-9);
        let mut m = SvrModel {
            scaler,
            w_rff,
            b_rff,
            coef: vec![0.0; dd],
            intercept: 0.0,
            y_mean,
            y_std,
        };
        // Features once (rows × D), then SGD on the ε-insensitive loss with L2 (Pegasos-style
        // step sizes, averaged iterates for stability).
        let n = y.len();
        let z: Vec<f32> = (0..n)
            .into_par_iter()
            .flat_map_iter(|i| {
                let mut xs = vec![0f32; d];
                let mut zi = vec![0f32; dd];
                m.features(&x[i * d..(i + 1) * d], &mut xs, &mut zi);
                zi
            })
            .collect();
        let lambda = 1e-5f32;
        let eps = p.svr_epsilon as f32;
        let mut w = vec![0f32; dd];
        let mut b = 0f32;
        let mut avg = vec![0f32; dd];
        let mut avg_b = 0f32;
        let mut t = 0u64;
        let mut order: Vec<usize> = (0..n).collect();
        let epochs = p.epochs.clamp(1, 50);
        for _ in 0..epochs {
            for i in (1..n).rev() {
                order.swap(i, rng.random_range(0..=i));
            }
            for &i in &order {
                t += 1;
                let eta = (1.0 / (lambda * (t as f32 + 1e4))).min(0.05);
                let zi = &z[i * dd..(i + 1) * dd];
                let target = ((y[i] - y_mean) / y_std) as f32;
                let pred: f32 = zi.iter().zip(&w).map(|(a, b)| a * b).sum::<f32>() + b;
                let r = pred - target;
                let g = if r > eps {
                    1.0
                } else if r < -eps {
                    -1.0
                } else {
                    0.0
                };
                let shrink = 1.0 - eta * lambda;
                for (wj, zj) in w.iter_mut().zip(zi) {
                    *wj = *wj * shrink - eta * g * zj;
                }
                b -= eta * g * 0.1;
                let a = 1.0 / t as f32;
                for (aj, wj) in avg.iter_mut().zip(&w) {
                    *aj += (wj - *aj) * a;
                }
                avg_b += (b - avg_b) * a;
            }
        }
        m.coef = avg;
        m.intercept = avg_b;
        m
    }
}

/// A two-hidden-layer ReLU perceptron on standardised inputs and target.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MlpModel {
    scaler: Standardizer,
    /// Layer weights, row-major `[out][in]`, and biases.
    w: [Vec<f32>; 3],
    b: [Vec<f32>; 3],
    dims: [usize; 4],
    y_mean: f64,
    y_std: f64,
}

impl MlpModel {
    fn forward(&self, xs: &[f32], h1: &mut [f32], h2: &mut [f32]) -> f32 {
        let [d0, d1, d2, _] = self.dims;
        dense(&self.w[0], &self.b[0], xs, h1, d0, true);
        dense(&self.w[1], &self.b[1], h1, h2, d1, true);
        let mut o = [0f32];
        dense(&self.w[2], &self.b[2], h2, &mut o, d2, false);
        o[0]
    }

    fn predict_row(&self, row: &[f32]) -> f64 {
        let mut xs = vec![0f32; self.dims[0]];
        let mut h1 = vec![0f32; self.dims[1]];
        let mut h2 = vec![0f32; self.dims[2]];
        self.scaler.apply(row, &mut xs);
        f64::from(self.forward(&xs, &mut h1, &mut h2)) * self.y_std + self.y_mean
    }

    fn fit(x: &[f32], y: &[f64], d: usize, p: &ModelParams) -> MlpModel {
        let mut rng = StdRng::seed_from_u64(p.seed ^ 0x4d4c50);
        let scaler = Standardizer::fit(x, d);
        let dims = [d, p.mlp_hidden[0], p.mlp_hidden[1], 1];
        let init = |rng: &mut StdRng, i: usize, o: usize| -> Vec<f32> {
            let s = (2.0 / i as f64).sqrt();
            let n = Normal::new(0.0, s).unwrap();
            (0..i * o).map(|_| n.sample(rng) as f32).collect()
        };
        let y_mean = y.iter().sum::<f64>() / y.len() as f64;
        let y_std = (y.iter().map(|v| (v - y_mean).powi(2)).sum::<f64>() / y.len() as f64)
            .sqrt()
            .max(1e-9);
        let mut m = MlpModel {
            scaler,
            w: [
                init(&mut rng, dims[0], dims[1]),
                init(&mut rng, dims[1], dims[2]),
                init(&mut rng, dims[2], 1),
            ],
            b: [vec![0.0; dims[1]], vec![0.0; dims[2]], vec![0.0; 1]],
            dims,
            y_mean,
            y_std,
        };
        let n = y.len();
        let xs: Vec<f32> = x
            .chunks(d)
            .flat_map(|r| {
                let mut o = vec![0f32; d];
                m.scaler.apply(r, &mut o);
                o
            })
            .collect();
        let ys: Vec<f32> = y.iter().map(|v| ((v - y_mean) / y_std) as f32).collect();
        // Hold out 10 % for early stopping.
        let mut order: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        let n_val = (n / 10).max(1).min(n - 1);
        let (val, train) = order.split_at(n_val);
        let mut train = train.to_vec();
        let mut adam = Adam::new(&m);
        let batch = 256;
        let mut best = (f32::INFINITY, m.clone());
        let mut bad_epochs = 0;
        for _epoch in 0..p.epochs.max(1) {
            for i in (1..train.len()).rev() {
                train.swap(i, rng.random_range(0..=i));
            }
            for chunk in train.chunks(batch) {
                // Partial gradients in parallel, summed in a fixed order: the same seed gives
                // the same network on any number of threads.
                let parts: Vec<Grads> = chunk
                    .par_chunks(64)
                    .map(|part| m.gradients(part, &xs, &ys))
                    .collect();
                let grads = parts.into_iter().fold(Grads::zeros(&m), Grads::add);
                adam.step(&mut m, &grads, chunk.len() as f32);
            }
            let mut h1 = vec![0f32; dims[1]];
            let mut h2 = vec![0f32; dims[2]];
            let mse: f32 = val
                .iter()
                .map(|&i| (m.forward(&xs[i * d..(i + 1) * d], &mut h1, &mut h2) - ys[i]).powi(2))
                .sum::<f32>()
                / val.len() as f32;
            if mse < best.0 - 1e-5 {
                best = (mse, m.clone());
                bad_epochs = 0;
            } else {
                bad_epochs += 1;
                if bad_epochs >= 3 {
                    break;
                }
            }
        }
        best.1
    }

    fn gradients(&self, rows: &[usize], xs: &[f32], ys: &[f32]) -> Grads {
        let [d0, d1, d2, _] = self.dims;
        let mut g = Grads::zeros(self);
        let mut h1 = vec![0f32; d1];
        let mut h2 = vec![0f32; d2];
        let mut g2 = vec![0f32; d2];
        let mut g1 = vec![0f32; d1];
        for &i in rows {
            let x = &xs[i * d0..(i + 1) * d0];
            let out = self.forward(x, &mut h1, &mut h2);
            let go = 2.0 * (out - ys[i]);
            // Output layer.
            for k in 0..d2 {
                g.w[2][k] += go * h2[k];
                g2[k] = if h2[k] > 0.0 { go * self.w[2][k] } else { 0.0 };
            }
            g.b[2][0] += go;
            // Second hidden layer.
            g1.fill(0.0);
            for (k, &gk) in g2.iter().enumerate() {
                if gk == 0.0 {
                    continue;
                }
                let row = &self.w[1][k * d1..(k + 1) * d1];
                let grow = &mut g.w[1][k * d1..(k + 1) * d1];
                for j in 0..d1 {
                    grow[j] += gk * h1[j];
                    g1[j] += gk * row[j];
                }
                g.b[1][k] += gk;
            }
            // First hidden layer.
            for j in 0..d1 {
                if h1[j] <= 0.0 {
                    continue;
                }
                let gj = g1[j];
                let grow = &mut g.w[0][j * d0..(j + 1) * d0];
                for (gw, xv) in grow.iter_mut().zip(x) {
                    *gw += gj * xv;
                }
                g.b[0][j] += gj;
            }
        }
        g
    }
}

fn dense(w: &[f32], b: &[f32], x: &[f32], out: &mut [f32], d_in: usize, relu: bool) {
    for (o, (row, bias)) in out.iter_mut().zip(w.chunks(d_in).zip(b)) {
        let s: f32 = row.iter().zip(x).map(|(a, b)| a * b).sum::<f32>() + bias;
        *o = if relu { s.max(0.0) } else { s };
    }
}

struct Grads {
    w: [Vec<f32>; 3],
    b: [Vec<f32>; 3],
}

impl Grads {
    fn zeros(m: &MlpModel) -> Grads {
        Grads {
            w: [
                vec![0.0; m.w[0].len()],
                vec![0.0; m.w[1].len()],
                vec![0.0; m.w[2].len()],
            ],
            b: [
                vec![0.0; m.b[0].len()],
                vec![0.0; m.b[1].len()],
                vec![0.0; m.b[2].len()],
            ],
        }
    }
    fn add(mut self, o: Grads) -> Grads {
        for l in 0..3 {
            self.w[l].iter_mut().zip(&o.w[l]).for_each(|(a, b)| *a += b);
            self.b[l].iter_mut().zip(&o.b[l]).for_each(|(a, b)| *a += b);
        }
        self
    }
}

struct Adam {
    m: Grads,
    v: Grads,
    t: i32,
}

impl Adam {
    fn new(model: &MlpModel) -> Adam {
        Adam {
            m: Grads::zeros(model),
            v: Grads::zeros(model),
            t: 0,
        }
    }
    fn step(&mut self, model: &mut MlpModel, g: &Grads, n: f32) {
        let (lr, b1, b2, eps) = (1e-3f32, 0.9f32, 0.999f32, 1e-8f32);
        self.t += 1;
        let c1 = 1.0 - b1.powi(self.t);
        let c2 = 1.0 - b2.powi(self.t);
        let upd = |p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32]| {
            for i in 0..p.len() {
                let gi = g[i] / n;
                m[i] = b1 * m[i] + (1.0 - b1) * gi;
                v[i] = b2 * v[i] + (1.0 - b2) * gi * gi;
                p[i] -= lr * (m[i] / c1) / ((v[i] / c2).sqrt() + eps);
            }
        };
        for l in 0..3 {
            upd(&mut model.w[l], &g.w[l], &mut self.m.w[l], &mut self.v.w[l]);
            upd(&mut model.b[l], &g.b[l], &mut self.m.b[l], &mut self.v.b[l]);
        }
    }
}

/// What a trained model holds.
pub enum Payload {
    Boost(Box<Boosted>),
    Svr(SvrModel),
    Mlp(MlpModel),
}

/// A tree ensemble: hessboost's model (training, saving, the general walk) and, where its trees
/// fit it, the flat one-row layout that predicts the same values faster ([`FlatForest`]).
pub struct Boosted {
    pub model: BoostedModel,
    flat: Option<FlatForest>,
}

impl Boosted {
    pub fn new(model: BoostedModel) -> Boosted {
        let flat = FlatForest::new(&model);
        Boosted { model, flat }
    }

    /// Whether one-row predictions take the flat layout.
    pub fn is_flat(&self) -> bool {
        self.flat.is_some()
    }

    fn predict_row(&self, row: &[f32]) -> f32 {
        self.flat
            .as_ref()
            .and_then(|f| f.predict_row(row))
            .unwrap_or_else(|| {
                self.model
                    .predict_row(row, Iterations::Best)
                    .unwrap_or(f32::NAN)
            })
    }
}

/// A trained model with its encoder: predicts from records or from the environment's inputs.
pub struct TrainedModel {
    pub kind: ModelKind,
    pub encoder: FeatureEncoder,
    pub params: ModelParams,
    pub payload: Payload,
    /// Boosting rounds kept (after early stopping), for tree models.
    pub rounds: Option<usize>,
    /// The training records' interval, hours ([`FuelModel::record_interval_h`]); 1 unless set
    /// with [`TrainedModel::with_record_interval_h`].
    pub record_interval_h: f64,
}

impl FuelModel for TrainedModel {
    fn predict_one(&self, x: &FuelInput) -> f64 {
        let mut row = [0f32; 96];
        let row = &mut row[..self.encoder.dim()];
        self.encoder.encode_into(x, row);
        self.predict_row(row)
    }

    fn record_interval_h(&self) -> f64 {
        self.record_interval_h
    }
}

impl TrainedModel {
    /// How one row is predicted: `flat` (the [`FlatForest`] layout), `trees` (hessboost's walk
    /// of a model the flat layout does not hold), or `dense` (SVR, MLP).
    pub fn row_layout(&self) -> &'static str {
        match &self.payload {
            Payload::Boost(b) if b.is_flat() => "flat",
            Payload::Boost(_) => "trees",
            _ => "dense",
        }
    }

    /// Predictions for a row-major matrix of this model's encoded features (in parallel).
    pub fn predict_matrix(&self, x: &[f32]) -> Vec<f64> {
        let d = self.encoder.dim();
        x.par_chunks(d).map(|r| self.predict_row(r)).collect()
    }

    /// One encoded row. Tree models never return a negative rate.
    pub fn predict_row(&self, row: &[f32]) -> f64 {
        let v = match &self.payload {
            Payload::Boost(b) => f64::from(b.predict_row(row)),
            Payload::Svr(s) => s.predict_row(row),
            Payload::Mlp(m) => m.predict_row(row),
        };
        v.max(0.0)
    }

    /// Fits a model of `kind` on an encoded matrix `x` (row-major, `encoder.dim()` columns) with
    /// targets `y`; `valid` (same layout) drives early stopping of the boosted kinds.
    pub fn fit(
        kind: ModelKind,
        encoder: FeatureEncoder,
        params: &ModelParams,
        x: &[f32],
        y: &[f64],
        valid: Option<(&[f32], &[f64])>,
    ) -> Result<TrainedModel, ModelError> {
        let d = encoder.dim();
        if x.len() != y.len() * d || y.is_empty() {
            return Err(ModelError::Invalid(format!(
                "{} rows of {} features expected, got {} values",
                y.len(),
                d,
                x.len()
            )));
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::Invalid("targets must be finite".into()));
        }
        let p = params;
        // What the booster and the dense models would accept but fit nothing with.
        let refuse = |msg: &str| Err(ModelError::Invalid(msg.into()));
        match kind {
            ModelKind::Gbdt | ModelKind::Lgbm if p.trees == 0 => {
                return refuse("trees (boosting rounds) must be at least 1")
            }
            ModelKind::Gbdt | ModelKind::Lgbm if !(p.colsample > 0.0 && p.colsample <= 1.0) => {
                return refuse(&format!("colsample must be in (0, 1], got {}", p.colsample))
            }
            ModelKind::Svr | ModelKind::Mlp if p.epochs == 0 || p.max_rows_dense == 0 => {
                return refuse("epochs and max_rows_dense must be at least 1")
            }
            _ => {}
        }
        let payload = match kind {
            ModelKind::Svr | ModelKind::Mlp => {
                let (xs, ys) = sample_rows(x, y, d, p.max_rows_dense, p.seed);
                if kind == ModelKind::Svr {
                    Payload::Svr(SvrModel::fit(&xs, &ys, d, p))
                } else {
                    Payload::Mlp(MlpModel::fit(&xs, &ys, d, p))
                }
            }
            _ => Payload::Boost(Box::new(Boosted::new(fit_boost(kind, p, x, y, d, valid)?))),
        };
        let rounds = match &payload {
            Payload::Boost(b) => Some(b.model.num_boost_rounds()),
            _ => None,
        };
        Ok(TrainedModel {
            kind,
            encoder,
            params: p.clone(),
            payload,
            rounds,
            record_interval_h: 1.0,
        })
    }

    /// The same model, stating the interval of the records it learned from (hours; see
    /// [`crate::records::record_interval_h`]).
    pub fn with_record_interval_h(mut self, hours: f64) -> Self {
        self.record_interval_h = hours;
        self
    }

    /// Saves as a versioned JSON file, atomically.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let payload = match &self.payload {
            Payload::Boost(b) => {
                let bytes = b.model.encode(ModelFormat::Json)?;
                serde_json::json!({ "hessboost_json": String::from_utf8_lossy(&bytes) })
            }
            Payload::Svr(s) => serde_json::json!({ "svr": s }),
            Payload::Mlp(m) => serde_json::json!({ "mlp": m }),
        };
        let doc = serde_json::json!({
            "format": FORMAT,
            "version": VERSION,
            "kind": self.kind,
            "encoder": self.encoder,
            "feature_names": self.encoder.names(),
            "params": self.params,
            "rounds": self.rounds,
            "record_interval_h": self.record_interval_h,
            "payload": payload,
        });
        let text = serde_json::to_vec(&doc).map_err(|e| ModelError::Invalid(e.to_string()))?;
        seaway_core::io::write_atomic(path, &text).map_err(|source| ModelError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    pub fn load(path: &Path) -> Result<TrainedModel, ModelError> {
        let p = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| ModelError::Io {
            path: p.clone(),
            source,
        })?;
        let fmt = |msg: String| ModelError::Format {
            path: p.clone(),
            msg,
        };
        let doc: serde_json::Value =
            serde_json::from_slice(&bytes).map_err(|e| fmt(e.to_string()))?;
        if doc.get("format").and_then(|f| f.as_str()) != Some(FORMAT) {
            return Err(fmt(format!("no \"format\": \"{FORMAT}\" field")));
        }
        let version = doc.get("version").and_then(|v| v.as_u64()).unwrap_or(0);
        if version != u64::from(VERSION) {
            return Err(ModelError::Version {
                path: p,
                found: version,
            });
        }
        let field = |k: &str| {
            doc.get(k)
                .cloned()
                .ok_or_else(|| fmt(format!("missing field `{k}`")))
        };
        let kind: ModelKind =
            serde_json::from_value(field("kind")?).map_err(|e| fmt(e.to_string()))?;
        let encoder: FeatureEncoder =
            serde_json::from_value(field("encoder")?).map_err(|e| fmt(e.to_string()))?;
        let params: ModelParams =
            serde_json::from_value(field("params")?).map_err(|e| fmt(e.to_string()))?;
        let rounds = doc
            .get("rounds")
            .and_then(|r| r.as_u64())
            .map(|r| r as usize);
        // Absent from files written before the field: those models learned from seaway's
        // hourly records.
        let record_interval_h = match doc.get("record_interval_h") {
            None => 1.0,
            Some(v) => match v.as_f64() {
                Some(h) if h.is_finite() && h > 0.0 => h,
                _ => {
                    return Err(fmt(format!(
                        "`record_interval_h` must be a positive number of hours, not {v}"
                    )))
                }
            },
        };
        let pl = field("payload")?;
        let payload = if let Some(s) = pl.get("hessboost_json").and_then(|s| s.as_str()) {
            Payload::Boost(Box::new(Boosted::new(
                BoostedModel::decode(s.as_bytes(), ModelFormat::Json)
                    .map_err(|e| fmt(e.to_string()))?,
            )))
        } else if let Some(s) = pl.get("svr") {
            Payload::Svr(serde_json::from_value(s.clone()).map_err(|e| fmt(e.to_string()))?)
        } else if let Some(m) = pl.get("mlp") {
            Payload::Mlp(serde_json::from_value(m.clone()).map_err(|e| fmt(e.to_string()))?)
        } else {
            return Err(fmt("unknown payload".into()));
        };
        // A model fitted on another feature set would read the environment's features as
        // others and predict nonsense without a word.
        let inputs = match &payload {
            Payload::Boost(b) => b.model.n_features(),
            Payload::Svr(m) => m.scaler.mean.len(),
            Payload::Mlp(m) => m.dims[0],
        };
        if inputs != encoder.dim() {
            return Err(fmt(format!(
                "the model takes {inputs} features, but its encoder ({:?} features) gives {}: \
                 a model for another feature set",
                encoder.mode,
                encoder.dim()
            )));
        }
        Ok(TrainedModel {
            kind,
            encoder,
            params,
            payload,
            rounds,
            record_interval_h,
        })
    }

    /// Loads an XGBoost JSON model (`booster.save_model("m.json")`) for prediction. Its
    /// features must be the encoder's, in the encoder's order.
    pub fn from_xgboost_json(
        path: &Path,
        encoder: FeatureEncoder,
    ) -> Result<TrainedModel, ModelError> {
        let p = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| ModelError::Io {
            path: p.clone(),
            source,
        })?;
        let b = BoostedModel::decode(&bytes, ModelFormat::XgboostJson).map_err(|e| {
            ModelError::Format {
                path: p.clone(),
                msg: e.to_string(),
            }
        })?;
        if b.n_features() != encoder.dim() {
            return Err(ModelError::Invalid(format!(
                "{p}: the model has {} features; the {:?} encoder has {}",
                b.n_features(),
                encoder.mode,
                encoder.dim()
            )));
        }
        let rounds = Some(b.num_boost_rounds());
        Ok(TrainedModel {
            kind: ModelKind::Gbdt,
            encoder,
            params: ModelParams::default(),
            payload: Payload::Boost(Box::new(Boosted::new(b))),
            rounds,
            // XGBoost's file does not say; seaway's records (and so `--export-split`) are hourly.
            record_interval_h: 1.0,
        })
    }
}

/// The small grid `fuel compare` searches for each kind on the validation split: the one
/// capacity knob that matters most, four settings each, so every model gets the same effort; the
/// ranges span both a fleet predicting its own ships (deep trees) and ships never seen (shallow).
pub fn tuning_grid(kind: ModelKind, base: &ModelParams) -> Vec<(String, ModelParams)> {
    let with = |f: &dyn Fn(&mut ModelParams)| {
        let mut p = base.clone();
        f(&mut p);
        p
    };
    match kind {
        ModelKind::Gbdt => [4, 6, 8, 10]
            .map(|d| (format!("depth={d}"), with(&|p| p.depth = d)))
            .to_vec(),
        ModelKind::Lgbm => [15, 63, 255, 1023]
            .map(|l| (format!("leaves={l}"), with(&|p| p.leaves = l)))
            .to_vec(),
        ModelKind::Rf | ModelKind::Et => [8, 12, 16, 24]
            .map(|d| (format!("depth={d}"), with(&|p| p.forest_depth = d)))
            .to_vec(),
        ModelKind::Mlp => [[32, 16], [64, 32], [128, 64], [256, 128]]
            .map(|h| {
                (
                    format!("hidden={}x{}", h[0], h[1]),
                    with(&|p| p.mlp_hidden = h),
                )
            })
            .to_vec(),
        ModelKind::Svr => [0.00125, 0.005, 0.02, 0.08]
            .map(|g| (format!("gamma={g}"), with(&|p| p.svr_gamma = g)))
            .to_vec(),
    }
}

fn sample_rows(x: &[f32], y: &[f64], d: usize, max: usize, seed: u64) -> (Vec<f32>, Vec<f64>) {
    let n = y.len();
    if n <= max {
        return (x.to_vec(), y.to_vec());
    }
    let mut rng = StdRng::seed_from_u64(seed ^ 0x5341_4d50);
    let mut idx: Vec<usize> = (0..n).collect();
    for i in 0..max {
        let j = rng.random_range(i..n);
        idx.swap(i, j);
    }
    let mut keep = idx[..max].to_vec();
    keep.sort_unstable();
    (
        keep.iter()
            .flat_map(|&i| x[i * d..(i + 1) * d].iter().copied())
            .collect(),
        keep.iter().map(|&i| y[i]).collect(),
    )
}

/// The forests' L2 regularisation of leaf weights: next to none, so a leaf is its rows' mean
/// (what [`crate::depth_limited`] rebuilds a cut node's weight with).
pub const FOREST_LAMBDA: f64 = 1e-5;

fn fit_boost(
    kind: ModelKind,
    p: &ModelParams,
    x: &[f32],
    y: &[f64],
    d: usize,
    valid: Option<(&[f32], &[f64])>,
) -> Result<BoostedModel, ModelError> {
    let yf: Vec<f32> = y.iter().map(|v| *v as f32).collect();
    let dtrain = DMatrix::from_dense(x, y.len(), d)?.with_labels(&yf)?;
    let mut b = TrainingParams::builder()
        .objective(Objective::SquaredError(RegLoss::default()))
        .tree_method(TreeMethod::Hist)
        .max_bin(p.bins)
        .seed(p.seed);
    b = if p.threads == 0 {
        b.global_pool()
    } else {
        b.nthread(p.threads)
    };
    let rounds;
    match kind {
        ModelKind::Gbdt => {
            b = b
                .max_depth(p.depth)
                .eta(p.learning_rate)
                .lambda(p.lambda)
                .grow_policy(GrowPolicy::DepthWise)
                .subsample(p.subsample)
                .colsample_bytree(p.colsample)
                .min_child_weight(p.min_child_weight);
            rounds = p.trees;
        }
        ModelKind::Lgbm => {
            b = b
                .grow_policy(GrowPolicy::LossGuide)
                .max_leaves(p.leaves)
                .unlimited_depth()
                .eta(p.learning_rate)
                .lambda(p.lambda)
                .subsample(p.subsample)
                .colsample_bytree(p.colsample)
                .min_child_weight(p.min_child_weight);
            rounds = p.trees;
        }
        ModelKind::Rf | ModelKind::Et => {
            b = b
                .num_parallel_tree(p.forest_trees)
                .max_depth(p.forest_depth)
                .eta(1.0)
                .lambda(FOREST_LAMBDA)
                // Breiman's (and R randomForest's) p/3 features per split for regression; extra
                // trees draw their thresholds at random over all features, as scikit-learn does.
                .colsample_bynode(if kind == ModelKind::Rf {
                    1.0 / 3.0
                } else {
                    1.0
                })
                .min_child_weight(2.0);
            b = if kind == ModelKind::Rf {
                b.subsample(0.632)
            } else {
                b.extra_trees(ExtraTrees::with_seed(p.seed))
            };
            rounds = 1;
        }
        _ => unreachable!("not a tree model"),
    }
    let params = b.build()?;
    let stop = NonZeroUsize::new(p.early_stopping_rounds).filter(|_| rounds > 1);
    match (valid, stop) {
        (Some((vx, vy)), Some(s)) if !vy.is_empty() => {
            let vyf: Vec<f32> = vy.iter().map(|v| *v as f32).collect();
            let dvalid = DMatrix::from_dense(vx, vy.len(), d)?.with_labels(&vyf)?;
            Ok(Trainer::new(&params, &dtrain, rounds)
                .eval(&dvalid, "valid")
                .early_stopping_rounds(s)
                .train()?
                .model)
        }
        _ => Ok(train(&params, &dtrain, rounds)?),
    }
}
