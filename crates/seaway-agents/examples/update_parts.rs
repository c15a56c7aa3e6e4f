//! Where the PPO update's time goes on this machine: forward+backward of the paper's network
//! at batch 256, split into the convolutions and the rest.
//!
//!     cargo run --release -p seaway-agents --example update_parts
use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use seaway_agents::nets::{batch_tensors, Critic, NetConfig};
use seaway_kernels::tensor::to_vec;
use std::time::Instant;

fn main() {
    let dev = seaway_kernels::device().autodiff();
    let net = NetConfig::new(9, Some([3, 64, 64]));
    let critic = Critic::new(&net, &dev);
    let b = 256;
    let states: Vec<f32> = (0..b * 9).map(|i| (i % 13) as f32 / 13.0).collect();
    let images: Vec<f32> = (0..b * 3 * 64 * 64)
        .map(|i| if i % 211 == 0 { 1.0 } else { 0.0 })
        .collect();
    let time = |name: &str, f: &dyn Fn()| {
        f();
        let t = Instant::now();
        for _ in 0..10 {
            f();
        }
        let ms = t.elapsed().as_secs_f64() * 100.0;
        println!(
            "{name:<40} {ms:8.2} ms per batch of {b} ({:.0} samples/s)",
            b as f64 * 1000.0 / ms
        );
    };
    time("critic forward+backward", &|| {
        let (s, i) = batch_tensors(&net, states.clone(), images.clone(), &dev);
        let v = critic.forward(s, i).sum();
        let _ = v.backward();
    });
    let ib = critic.trunk.image.as_ref().unwrap();
    time("image branch: conv1 fwd+bwd", &|| {
        let (_, i) = batch_tensors(&net, states.clone(), images.clone(), &dev);
        let x = ib
            .conv1
            .pointwise
            .forward(ib.conv1.depthwise.forward(i.unwrap()));
        let _ = x.sum().backward();
    });
    time("image branch: pointwise1 fwd+bwd", &|| {
        let x = Tensor::<4>::ones([b, 32, 32, 3], &dev).require_grad();
        let _ = ib.conv1.pointwise.forward(x).sum().backward();
    });
    time("image branch: depthwise1 fwd+bwd", &|| {
        let (_, i) = batch_tensors(&net, states.clone(), images.clone(), &dev);
        let x = ib.conv1.depthwise.forward(i.unwrap());
        let _ = x.sum().backward();
    });
    time("image branch: conv1+conv2 fwd+bwd", &|| {
        let (_, i) = batch_tensors(&net, states.clone(), images.clone(), &dev);
        let x = ib
            .conv1
            .pointwise
            .forward(ib.conv1.depthwise.forward(i.unwrap()));
        let x = ib.conv2.pointwise.forward(ib.conv2.depthwise.forward(x));
        let _ = x.sum().backward();
    });
    time("image branch: both convs fused fwd+bwd", &|| {
        let (_, i) = batch_tensors(&net, states.clone(), images.clone(), &dev);
        let _ = ib.convs(i.unwrap()).sum().backward();
    });
    time("image branch: depthwise2 fwd+bwd", &|| {
        let x = Tensor::<4>::ones([b, 32, 32, 16], &dev).require_grad();
        let _ = ib.conv2.depthwise.forward(x).sum().backward();
    });
    time("depthwise2 as composed tensor ops", &|| {
        let x = Tensor::<4>::ones([b, 32, 32, 16], &dev).require_grad();
        let d = &ib.conv2.depthwise;
        let y = seaway_kernels::depthwise::composed(x, d.weight.val(), d.bias.val());
        let _ = y.sum().backward();
    });
    let flat: Vec<f32> = (0..b * 8192).map(|i| (i % 7) as f32 * 0.01).collect();
    time("dense 8192->64 fwd+bwd", &|| {
        let x = Tensor::<2>::from_data(TensorData::new(flat.clone(), [b, 8192]), &dev);
        let _ = ib.dense.forward(x).sum().backward();
    });
    time("building the input tensors", &|| {
        let (s, i) = batch_tensors(&net, states.clone(), images.clone(), &dev);
        let _ = (s, i);
    });
    let _ = to_vec(critic.value.weight.val());
    let _ = critic.valid();
}
