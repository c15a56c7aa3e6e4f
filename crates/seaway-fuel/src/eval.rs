//! Metrics and the split by vessel and by time.

use crate::records::Record;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub mae: f64,
    pub rmse: f64,
    pub r2: f64,
}

pub fn metrics(pred: &[f64], truth: &[f64]) -> Metrics {
    let n = truth.len().max(1) as f64;
    let mean = truth.iter().sum::<f64>() / n;
    let (mut ae, mut se, mut tot) = (0.0, 0.0, 0.0);
    for (p, t) in pred.iter().zip(truth) {
        ae += (p - t).abs();
        se += (p - t).powi(2);
        tot += (t - mean).powi(2);
    }
    Metrics {
        mae: ae / n,
        rmse: (se / n).sqrt(),
        r2: if tot > 0.0 { 1.0 - se / tot } else { 0.0 },
    }
}

/// Train, validation and test rows.
#[derive(Debug, Clone, Default)]
pub struct Split {
    pub train: Vec<usize>,
    pub valid: Vec<usize>,
    pub test: Vec<usize>,
}

/// Splits by vessel and by time, so that no vessel-day is on both sides: test = the held-out
/// vessels (every fifth by a seeded shuffle) after the time cut (70 % of the span); train = the
/// other vessels before it, of which every tenth vessel is kept for validation. Rows of held-out
/// vessels before the cut and of training vessels after it are left out.
pub fn split_by_vessel_and_time(records: &[Record], seed: u64) -> Split {
    use rand::seq::SliceRandom;
    use rand::SeedableRng;
    let mut vessels: Vec<u32> = records.iter().map(|r| r.vessel_id).collect();
    vessels.sort_unstable();
    vessels.dedup();
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    vessels.shuffle(&mut rng);
    let n_test = (vessels.len() / 5).max(1);
    let n_valid = ((vessels.len() - n_test) / 10).max(usize::from(vessels.len() > n_test + 1));
    let test: std::collections::HashSet<u32> = vessels[..n_test].iter().copied().collect();
    let valid: std::collections::HashSet<u32> =
        vessels[n_test..n_test + n_valid].iter().copied().collect();
    let t0 = records.iter().map(|r| r.time_ms).min().unwrap_or(0);
    let t1 = records.iter().map(|r| r.time_ms).max().unwrap_or(0);
    let cut = t0 + ((t1 - t0) as f64 * 0.7) as i64;
    let mut s = Split::default();
    for (i, r) in records.iter().enumerate() {
        let late = r.time_ms >= cut;
        match (
            test.contains(&r.vessel_id),
            valid.contains(&r.vessel_id),
            late,
        ) {
            (true, _, true) => s.test.push(i),
            (false, true, false) => s.valid.push(i),
            (false, false, false) => s.train.push(i),
            _ => {}
        }
    }
    s
}
