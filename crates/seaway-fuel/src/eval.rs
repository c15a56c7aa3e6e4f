//! Metrics and the splits that keep every vessel-day on one side.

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

/// How records are split into train, validation and test. Every kind keeps each vessel-day
/// (the unit of a noon report) on one side, so no day of one ship leaks from training to test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SplitKind {
    /// Whole vessel-days drawn at random: 70 % train, 10 % validation, 20 % test. A company
    /// predicting its own fleet's fuel, as in the paper's noon reports.
    #[default]
    VesselDay,
    /// Every vessel; train and validation before 70 % of the span (validation the last 10 % of
    /// that), test after it: the fleet's future.
    Later,
    /// Held-out vessels after the time cut: ships never seen, in a later period.
    Unseen,
}

impl SplitKind {
    pub const NAMES: &'static str = "vessel-day, later, unseen";

    pub fn parse(s: &str) -> Option<SplitKind> {
        match s {
            "vessel-day" => Some(SplitKind::VesselDay),
            "later" => Some(SplitKind::Later),
            "unseen" => Some(SplitKind::Unseen),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SplitKind::VesselDay => "vessel-day",
            SplitKind::Later => "later",
            SplitKind::Unseen => "unseen",
        }
    }

    /// What the split holds out, in words for table captions.
    pub fn describe(self) -> &'static str {
        match self {
            SplitKind::VesselDay => "random vessel-days",
            SplitKind::Later => "every vessel, last 30 % of the span",
            SplitKind::Unseen => "unseen vessels, last 30 % of the span",
        }
    }
}

/// Splits `records` the way `kind` says; `seed` draws the vessel-days or the held-out vessels.
pub fn split(records: &[Record], kind: SplitKind, seed: u64) -> Split {
    match kind {
        SplitKind::VesselDay => split_by_vessel_day(records, seed),
        SplitKind::Later => split_later(records),
        SplitKind::Unseen => split_by_vessel_and_time(records, seed),
    }
}

const DAY_MS: i64 = 86_400_000;

fn span(records: &[Record]) -> (i64, i64) {
    let t0 = records.iter().map(|r| r.time_ms).min().unwrap_or(0);
    let t1 = records.iter().map(|r| r.time_ms).max().unwrap_or(0);
    (t0, t1)
}

/// Each (vessel, UTC day) goes wholly to one side, drawn by a seeded hash of the pair.
pub fn split_by_vessel_day(records: &[Record], seed: u64) -> Split {
    let mut s = Split::default();
    for (i, r) in records.iter().enumerate() {
        let day = r.time_ms.div_euclid(DAY_MS) as u64;
        let u = unit_hash(seed, u64::from(r.vessel_id), day);
        match u {
            u if u < 0.7 => s.train.push(i),
            u if u < 0.8 => s.valid.push(i),
            _ => s.test.push(i),
        }
    }
    s
}

/// A number in [0, 1) from (seed, a, b): SplitMix64 finaliser over the mixed words.
fn unit_hash(seed: u64, a: u64, b: u64) -> f64 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(a.wrapping_mul(0xBF58_476D_1CE4_E5B9))
        .wrapping_add(b.wrapping_mul(0x94D0_49BB_1331_11EB));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Every vessel: train before 60 % of the span, validation 60–70 %, test from 70 %; the cuts fall
/// on UTC day boundaries so no vessel-day straddles them.
pub fn split_later(records: &[Record]) -> Split {
    let (t0, t1) = span(records);
    let day_cut = |f: f64| {
        let t = t0 + ((t1 - t0) as f64 * f) as i64;
        t.div_euclid(DAY_MS) * DAY_MS
    };
    let (valid_from, test_from) = (day_cut(0.6), day_cut(0.7));
    let mut s = Split::default();
    for (i, r) in records.iter().enumerate() {
        if r.time_ms >= test_from {
            s.test.push(i);
        } else if r.time_ms >= valid_from {
            s.valid.push(i);
        } else {
            s.train.push(i);
        }
    }
    s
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
    let (t0, t1) = span(records);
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
