//! `seaway demo`: what exists of the pipeline, on the embedded defaults.

use crate::ais_cmd::{run_synth, SynthArgs};
use anyhow::Result;
use clap::Args;
use seaway_fuel::eval::{metrics, split_by_vessel_and_time};
use seaway_fuel::models::{ModelKind, ModelParams, TrainedModel};
use seaway_fuel::records::write_records;
use seaway_fuel::synth::{generate_fleet, FleetConfig};
use seaway_fuel::{FeatureEncoder, FeatureMode, Record};
use std::path::PathBuf;

#[derive(Args)]
pub struct DemoArgs {
    /// Folder for the demo's outputs.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub fn run(a: DemoArgs) -> Result<()> {
    std::fs::create_dir_all(&a.out)?;
    let tracks = a.out.join("traffic.parquet");
    println!("seaway demo, step 1/2: the AIS pipeline on the embedded default traffic");
    println!(
        "  generating 24 h of traffic south of Sri Lanka (300 vessels at a time, seed {})",
        a.seed
    );
    run_synth(SynthArgs {
        region: "default".into(),
        start: "2024-02-08T00:00:00Z".into(),
        hours: 24.0,
        vessels: 300,
        seed: a.seed,
        interval: "10m".into(),
        out: tracks.clone(),
        json: false,
    })?;

    println!();
    println!("seaway demo, step 2/2: the fuel model");
    let cfg = FleetConfig {
        vessels: 120,
        days: 30.0,
        seed: a.seed,
        ..Default::default()
    };
    let recs = generate_fleet(&cfg);
    let records = a.out.join("fuel_records.csv");
    write_records(&records, &recs)?;
    println!(
        "  generated {} hourly records of {} vessels over {} days: {}",
        recs.len(),
        cfg.vessels,
        cfg.days,
        records.display()
    );
    let split = split_by_vessel_and_time(&recs, a.seed);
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
    let params = ModelParams {
        depth: 4,
        trees: 600,
        early_stopping_rounds: 50,
        ..ModelParams::default()
    };
    let m = TrainedModel::fit(ModelKind::Gbdt, enc, &params, &x, &y, Some((&vx, &vy)))?;
    let mt = metrics(&m.predict_matrix(&tx), &ty);
    let model = a.out.join("fuel_gbdt.json");
    m.save(&model)?;
    println!(
        "  GBDT on the paper's 86 features, tested on unseen vessels after the training period: MAE {:.3} t/h, RMSE {:.3} t/h, R² {:.3}",
        mt.mae, mt.rmse, mt.r2
    );
    println!("  model: {}", model.display());
    println!();
    println!(
        "The traffic diffusion model, environment, agents and report are not built yet; the demo"
    );
    println!("will run them here as they land. Look further with:");
    println!("  seaway ais stats {}", tracks.display());
    println!("  seaway fuel compare --data {}", records.display());
    Ok(())
}
