//! Tensor helpers every model crate uses: values out of a tensor, and one module's parameters
//! averaged into another's (target networks, the diffusion model's EMA).

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param, ParamId};
use burn::tensor::Tensor;
use std::collections::HashMap;

/// A tensor's values as a `Vec<f32>`.
pub fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .try_to_vec::<f32>()
        .expect("f32 tensors hold f32 data")
}

/// Float parameters of a module by id, flattened.
struct Collect(HashMap<ParamId, Tensor<1>>);
impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
        self.0.insert(p.id, p.val().detach().flatten(0, D - 1));
    }
}

/// target ← τ·online + (1 − τ)·target, parameter by parameter (clones share ids).
struct Polyak {
    online: HashMap<ParamId, Tensor<1>>,
    tau: f32,
}
impl ModuleMapper for Polyak {
    fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let Some(o) = self.online.get(&p.id).cloned() else {
            return p;
        };
        let tau = self.tau;
        p.map(|t| {
            let shape = t.shape();
            (t.detach().mul_scalar(1.0 - tau) + o.reshape(shape).mul_scalar(tau)).detach()
        })
    }
}

/// Soft (τ < 1) or hard (τ = 1) update of a target network.
pub fn soft_update<M: Module>(target: M, online: &M, tau: f32) -> M {
    let mut c = Collect(HashMap::new());
    online.visit(&mut c);
    target.map(&mut Polyak { online: c.0, tau })
}
