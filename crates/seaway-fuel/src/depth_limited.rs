//! A random forest (or extra trees) cut at a smaller depth: the forest that a fit of the same
//! settings at that depth grows, read off one deeper fit.
//!
//! hessboost grows a forest's trees depth-wise, and nothing a node decides depends on how deep
//! the tree may grow below it: its rows (the tree's bootstrap sample, drawn before growth), its
//! candidate features and extra-trees thresholds (drawn from the tree's generator as the nodes
//! are grown, the shallower levels' draws coming first), its split. So the top `d` levels of a
//! depth-24 tree are the depth-`d` tree, node for node (a test holds the structures equal, and
//! would catch a hessboost that drew otherwise). What the deep fit
//! does not store is the weight a cut node would have as a leaf, `−G / (H + λ)` over its rows;
//! it is rebuilt from the leaves below, each `G = −w (H + λ)`, so a cut leaf agrees with the
//! shallow fit's to the rounding of those sums (about 1e-6 relative), not to the bit.
//!
//! Tuning a forest's depth on the validation rows then takes one fit instead of one a setting
//! (`fuel compare --tune`: four).

use hessboost::prelude::*;

/// One node of a cut tree: a split, or a leaf when `left` is `u32::MAX`.
#[derive(Debug, Clone, Copy)]
struct Node {
    feature: u32,
    threshold: f32,
    default_left: bool,
    left: u32,
    right: u32,
    value: f32,
}

const LEAF: u32 = u32::MAX;

pub struct DepthLimited {
    base: f32,
    /// Per tree: its weight and its nodes, the root first.
    trees: Vec<(f32, Vec<Node>)>,
}

impl DepthLimited {
    /// `model`'s trees cut at `depth` levels of splits, their cut nodes weighted as leaves with
    /// the L2 regularisation `lambda` the forest was fitted with; `None` for a model this does
    /// not cover (more than one output, vector, linear or categorical leaves, shrinkage).
    pub fn new(model: &BoostedModel, depth: usize, lambda: f64) -> Option<DepthLimited> {
        if model.n_outputs() != 1
            || model.has_vector_leaves()
            || model.linear().is_some()
            || model.shrinkage().is_some()
        {
            return None;
        }
        let mut trees = Vec::with_capacity(model.trees().len());
        for (t, w) in model.trees().iter().zip(model.tree_weights()) {
            if t.linear_leaves().is_some() {
                return None;
            }
            let src = t.nodes();
            let mut out = Vec::new();
            cut(src, 0, depth, lambda, &mut out)?;
            trees.push((w, out));
        }
        Some(DepthLimited {
            base: model.base_score(),
            trees,
        })
    }

    /// The prediction for one encoded row, summed as hessboost sums (`f32`, tree order, from
    /// the base score); a value that is not finite follows each node's default direction.
    pub fn predict_row(&self, row: &[f32]) -> f32 {
        let mut sum = self.base;
        for (w, nodes) in &self.trees {
            let mut n = &nodes[0];
            while n.left != LEAF {
                let x = row.get(n.feature as usize).copied().unwrap_or(f32::NAN);
                let left = if x.is_finite() {
                    x < n.threshold
                } else {
                    n.default_left
                };
                n = &nodes[if left { n.left } else { n.right } as usize];
            }
            sum += w * n.value;
        }
        sum
    }
}

/// Appends the cut subtree of `src[i]` (at most `depth` levels of splits) to `out`; `None` for
/// a categorical split or a broken child index.
fn cut(
    src: &[hessboost::tree::Node],
    i: usize,
    depth: usize,
    lambda: f64,
    out: &mut Vec<Node>,
) -> Option<()> {
    let n = src.get(i)?;
    let at = out.len();
    out.push(Node {
        feature: n.split_feature,
        threshold: n.split_cond,
        default_left: n.default_left,
        left: LEAF,
        right: LEAF,
        value: n.leaf_value,
    });
    if n.is_leaf() {
        return Some(());
    }
    if n.is_categorical {
        return None;
    }
    if depth == 0 {
        // A leaf here: the weight of all the rows below.
        let (g, h) = sums(src, i, lambda)?;
        out[at].value = (-g / (h + lambda)) as f32;
        return Some(());
    }
    let l = out.len() as u32;
    cut(src, n.left as usize, depth - 1, lambda, out)?;
    let r = out.len() as u32;
    cut(src, n.right as usize, depth - 1, lambda, out)?;
    (out[at].left, out[at].right) = (l, r);
    Some(())
}

/// (G, H) of the rows under `src[i]`, from its leaves.
fn sums(src: &[hessboost::tree::Node], i: usize, lambda: f64) -> Option<(f64, f64)> {
    let n = src.get(i)?;
    if n.is_leaf() {
        let h = f64::from(n.sum_hess);
        return Some((-f64::from(n.leaf_value) * (h + lambda), h));
    }
    let a = sums(src, n.left as usize, lambda)?;
    let b = sums(src, n.right as usize, lambda)?;
    Some((a.0 + b.0, a.1 + b.1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::{ModelKind, ModelParams, Payload, TrainedModel, FOREST_LAMBDA};
    use crate::synth::encoded_fleet;

    fn same_top(
        a: &[hessboost::tree::Node],
        ia: usize,
        b: &[hessboost::tree::Node],
        ib: usize,
    ) -> bool {
        let (x, y) = (&a[ia], &b[ib]);
        if x.is_leaf() {
            return true;
        }
        !y.is_leaf()
            && x.split_feature == y.split_feature
            && x.split_cond == y.split_cond
            && x.default_left == y.default_left
            && same_top(a, x.left as usize, b, y.left as usize)
            && same_top(a, x.right as usize, b, y.right as usize)
    }

    /// For both forests seaway fits, a depth-5 fit is the depth-10 fit's top five levels, and
    /// the cut forest predicts what the depth-5 fit predicts, to float rounding.
    #[test]
    fn a_deep_forest_cut_is_the_shallow_forest() {
        let (_, enc, x, y) = encoded_fleet(12, 20.0, 3);
        let d = enc.dim();
        for kind in [ModelKind::Rf, ModelKind::Et] {
            let fit = |depth| {
                let p = ModelParams {
                    forest_depth: depth,
                    forest_trees: 12,
                    threads: 2,
                    ..ModelParams::default()
                };
                let m = TrainedModel::fit(kind, enc, &p, &x, &y, None).unwrap();
                let Payload::Boost(b) = m.payload else {
                    unreachable!("a forest is boosted")
                };
                b.model
            };
            let (shallow, deep) = (fit(5), fit(10));
            assert!(deep.trees().iter().any(|t| t.depth() > 5), "{kind:?}");
            for (a, b) in shallow.trees().iter().zip(deep.trees()) {
                assert!(same_top(a.nodes(), 0, b.nodes(), 0), "{kind:?}");
            }
            let cut = DepthLimited::new(&deep, 5, FOREST_LAMBDA).unwrap();
            let full = DepthLimited::new(&deep, 64, FOREST_LAMBDA).unwrap();
            for r in x.chunks(d) {
                let want = shallow.predict_row(r, Iterations::Best).unwrap();
                let got = cut.predict_row(r);
                assert!(
                    (got - want).abs() <= 1e-5 * want.abs().max(1e-3),
                    "{kind:?}: {got} against {want}"
                );
                // Uncut, it is the deep forest to the bit.
                let deep_want = deep.predict_row(r, Iterations::Best).unwrap();
                assert_eq!(full.predict_row(r).to_bits(), deep_want.to_bits());
            }
        }
    }
}
