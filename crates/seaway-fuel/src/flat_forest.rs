//! A one-row predictor for depth-limited tree ensembles, laid out for the environment's case:
//! one record at a time, on one thread, every step.
//!
//! hessboost's row walk follows child pointers through 40-byte nodes; a depth-8, 300-tree model
//! is then more than this machine's L2 and one row costs ~5 µs. Here every tree is stored as a
//! perfect binary tree of the forest's depth in breadth-first order, so a child's position is
//! `2i + 1 + go_right` and no pointers are stored, and every threshold is replaced by its rank
//! among the distinct thresholds of its feature: the row is ranked once per feature ("bins"),
//! each node is a 2-byte (feature, rank) code, and `x < threshold` becomes
//! `rank(x) < rank(threshold) + 1` exactly. Trees are walked eight at a time so their
//! independent loads overlap, and their values are added in tree order with hessboost's own
//! arithmetic (`sum += weight · leaf` in `f32`, from the base score), so predictions equal
//! hessboost's bit for bit (a test checks it for every tree kind seaway trains).
//!
//! A node above a leaf that is shallower than the forest's depth is padded with "always left"
//! codes, and the leaf's value is copied to every slot below it.

use hessboost::objective::Objective;
use hessboost::prelude::*;

/// Deepest forest stored in the perfect layout: 2^10 leaves a tree. Deeper ones (leaf-wise
/// trees, random forests) keep hessboost's walk.
const MAX_DEPTH: usize = 10;
/// The node code that sends every row left: it tests a feature slot past the model's features,
/// whose rank is always 0, against rank 1.
const ALWAYS_LEFT: u16 = 0xFF01;

pub struct FlatForest {
    depth: usize,
    n_features: usize,
    base: f32,
    /// Per tree, in tree order.
    weights: Vec<f32>,
    /// Per tree `2^depth − 1` node codes: feature in the high byte, the rank the row's value
    /// must reach to go right in the low byte.
    nodes: Vec<u16>,
    /// Per tree `2^depth` leaf values.
    leaves: Vec<f32>,
    /// Per feature, its distinct thresholds in increasing order (`cut_start[f]..cut_start[f+1]`).
    cuts: Vec<f32>,
    cut_start: Vec<usize>,
}

impl FlatForest {
    /// The flat form of `model`'s trees up to `Iterations::Best`, or `None` for a model this
    /// layout does not cover (not squared-error regression, deeper than `MAX_DEPTH`, more than
    /// 255 features or 255 thresholds on one feature, categorical or linear leaves, vector
    /// leaves, model shrinkage, gblinear).
    pub fn new(model: &BoostedModel) -> Option<FlatForest> {
        let squared = matches!(
            model.objective().built_in(),
            Some(Objective::SquaredError(_))
        );
        if !squared
            || model.n_outputs() != 1
            || model.has_vector_leaves()
            || model.linear().is_some()
            || model.shrinkage().is_some()
            || model.n_features() > 255
        {
            return None;
        }
        let per = model.trees_per_iteration();
        let n_trees = match model.best_iteration() {
            Some(b) => ((b + 1) * per).min(model.trees().len()),
            None => model.trees().len(),
        };
        let trees = &model.trees()[..n_trees];
        let weights: Vec<f32> = model.tree_weights().take(n_trees).collect();
        let n_features = model.n_features();
        let mut per_feature: Vec<Vec<f32>> = vec![Vec::new(); n_features];
        let mut depth = 0;
        for t in trees {
            if t.linear_leaves().is_some() {
                return None;
            }
            let nodes = t.nodes();
            let mut stack = vec![(0usize, 0usize)];
            while let Some((i, d)) = stack.pop() {
                let n = nodes.get(i)?;
                if n.is_leaf() {
                    depth = depth.max(d);
                    continue;
                }
                if n.is_categorical || n.split_feature as usize >= n_features {
                    return None;
                }
                per_feature[n.split_feature as usize].push(n.split_cond);
                stack.push((n.left as usize, d + 1));
                stack.push((n.right as usize, d + 1));
            }
        }
        if depth > MAX_DEPTH {
            return None;
        }
        let mut cuts = Vec::new();
        let mut cut_start = vec![0];
        for c in &mut per_feature {
            c.sort_by(f32::total_cmp);
            c.dedup_by(|a, b| a == b);
            if c.len() > 255 {
                return None;
            }
            cuts.extend_from_slice(c);
            cut_start.push(cuts.len());
        }
        let n_nodes = (1usize << depth) - 1;
        let mut out = FlatForest {
            depth,
            n_features,
            base: model.base_score(),
            weights,
            nodes: vec![ALWAYS_LEFT; n_nodes * trees.len()],
            leaves: vec![0.0; (n_nodes + 1) * trees.len()],
            cuts,
            cut_start,
        };
        for (k, t) in trees.iter().enumerate() {
            out.lay_out(k, t.nodes(), 0, 0);
        }
        Some(out)
    }

    /// Writes the subtree of hessboost node `i` into slot `slot` of tree `k`.
    fn lay_out(&mut self, k: usize, nodes: &[hessboost::tree::Node], i: usize, slot: usize) {
        let n_nodes = (1usize << self.depth) - 1;
        let n = &nodes[i];
        if slot >= n_nodes {
            self.leaves[k * (n_nodes + 1) + slot - n_nodes] = n.leaf_value;
            return;
        }
        if n.is_leaf() {
            // "Always left" down to the leaves; every leaf slot below holds this value.
            let (mut lo, mut hi) = (slot, slot);
            while lo < n_nodes {
                lo = 2 * lo + 1;
                hi = 2 * hi + 2;
            }
            let base = k * (n_nodes + 1);
            self.leaves[base + lo - n_nodes..=base + hi - n_nodes].fill(n.leaf_value);
            return;
        }
        let f = n.split_feature as usize;
        let cuts = &self.cuts[self.cut_start[f]..self.cut_start[f + 1]];
        // Rank of the threshold among its feature's cuts, plus one: a row whose rank (number of
        // cuts ≤ its value) reaches it has value ≥ threshold, and goes right.
        let rank = cuts.partition_point(|&c| c < n.split_cond) + 1;
        self.nodes[k * n_nodes + slot] = ((f as u16) << 8) | rank as u16;
        self.lay_out(k, nodes, n.left as usize, 2 * slot + 1);
        self.lay_out(k, nodes, n.right as usize, 2 * slot + 2);
    }

    /// The prediction for one encoded row, or `None` when it holds a value that is not finite
    /// (hessboost's walk decides those: missing values follow each node's default direction).
    pub fn predict_row(&self, row: &[f32]) -> Option<f32> {
        debug_assert_eq!(row.len(), self.n_features);
        let mut ranks = [0u8; 256];
        for (f, &x) in row.iter().enumerate() {
            if !x.is_finite() {
                return None;
            }
            let cuts = &self.cuts[self.cut_start[f]..self.cut_start[f + 1]];
            ranks[f] = match cuts {
                [] => 0,
                [c] => u8::from(*c <= x),
                _ => cuts.partition_point(|&c| c <= x) as u8,
            };
        }
        Some(self.walk(&ranks))
    }

    fn walk(&self, ranks: &[u8; 256]) -> f32 {
        const LANES: usize = 8;
        let n_nodes = (1usize << self.depth) - 1;
        let trees = self.weights.len();
        let full = trees - trees % LANES;
        let mut sum = self.base;
        for t in (0..full).step_by(LANES) {
            let nodes = &self.nodes[t * n_nodes..(t + LANES) * n_nodes];
            let mut at = [0usize; LANES];
            for _ in 0..self.depth {
                for (l, i) in at.iter_mut().enumerate() {
                    // SAFETY: after `k` levels `i < 2^k − 1 ≤ n_nodes`, so `l·n_nodes + i` is
                    // inside this block's `LANES · n_nodes` codes; a code's high byte is a
                    // feature below 256, the length of `ranks`.
                    let right = unsafe {
                        let code = *nodes.get_unchecked(l * n_nodes + *i);
                        *ranks.get_unchecked(usize::from(code >> 8)) >= code as u8
                    };
                    *i = 2 * *i + 1 + usize::from(right);
                }
            }
            for (l, i) in at.iter().enumerate() {
                let v = self.leaves[(t + l) * (n_nodes + 1) + *i - n_nodes];
                sum += self.weights[t + l] * v;
            }
        }
        for t in full..trees {
            let nodes = &self.nodes[t * n_nodes..(t + 1) * n_nodes];
            let mut i = 0;
            for _ in 0..self.depth {
                let code = nodes[i];
                i = 2 * i + 1 + usize::from(ranks[usize::from(code >> 8)] >= code as u8);
            }
            sum += self.weights[t] * self.leaves[t * (n_nodes + 1) + i - n_nodes];
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::{ModelKind, ModelParams, Payload, TrainedModel};
    use crate::synth::encoded_fleet;

    /// Every tree kind seaway trains predicts exactly what hessboost predicts, on rows the
    /// models saw and on rows far outside them (values on and between thresholds included).
    #[test]
    fn flat_forest_equals_hessboost_bit_for_bit() {
        let (_, enc, x, y) = encoded_fleet(12, 20.0, 3);
        let d = enc.dim();
        let mut covered = 0;
        for (kind, depth) in [
            (ModelKind::Gbdt, 6),
            (ModelKind::Gbdt, 10),
            (ModelKind::Rf, 8),
            (ModelKind::Et, 8),
            (ModelKind::Lgbm, 0),
        ] {
            let p = ModelParams {
                trees: 60,
                depth,
                forest_depth: depth,
                forest_trees: 20,
                leaves: 31,
                early_stopping_rounds: 5,
                threads: 1,
                ..ModelParams::default()
            };
            let n_fit = y.len() * 4 / 5;
            let m = TrainedModel::fit(
                kind,
                enc,
                &p,
                &x[..n_fit * d],
                &y[..n_fit],
                Some((&x[n_fit * d..], &y[n_fit..])),
            )
            .unwrap();
            let Payload::Boost(boosted) = &m.payload else {
                unreachable!()
            };
            let b = &boosted.model;
            let Some(flat) = FlatForest::new(b) else {
                // Leaf-wise trees may be deeper than the flat layout holds.
                assert!(
                    kind == ModelKind::Lgbm,
                    "{kind:?} depth {depth} not laid out"
                );
                continue;
            };
            covered += 1;
            let mut rows: Vec<Vec<f32>> = x.chunks(d).step_by(7).map(|r| r.to_vec()).collect();
            // Values exactly on every threshold, and far outside the training range.
            for (f, w) in flat.cut_start.windows(2).enumerate() {
                for &c in &flat.cuts[w[0]..w[1]] {
                    let mut r = x[..d].to_vec();
                    r[f] = c;
                    rows.push(r.clone());
                    r[f] = c.next_down();
                    rows.push(r);
                }
            }
            rows.push(vec![1e9; d]);
            rows.push(vec![-1e9; d]);
            for r in &rows {
                let want = b.predict_row(r, Iterations::Best).unwrap();
                let got = flat.predict_row(r).unwrap();
                assert_eq!(got.to_bits(), want.to_bits(), "{kind:?} depth {depth}");
            }
            assert!(flat.predict_row(&vec![f32::NAN; d]).is_none());
        }
        assert!(covered >= 4);
    }
}
