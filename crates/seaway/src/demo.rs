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
    println!("seaway demo, step 1/5: the AIS pipeline on the embedded default traffic");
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
    println!("seaway demo, step 2/5: the fuel model");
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
        "seaway demo, step 3/5: the environment with that fuel model, and the reference policies"
    );
    let world = crate::env_cmd::load_world("case2", Some(&model))?;
    let mut env = seaway_sim::env::NavEnv::new(world.clone())?;
    let omega_f = world.scenario.curriculum.episodes;
    for (name, mut policy) in [
        (
            "straight",
            Box::new(seaway_sim::policy::Straight) as Box<dyn seaway_sim::policy::Policy>,
        ),
        ("planner", Box::new(seaway_sim::policy::Planner::default())),
    ] {
        let m = seaway_sim::policy::run_episode(&mut env, policy.as_mut(), a.seed, omega_f)?;
        println!(
            "  case2 (round Sri Lanka), {name:<8}: {:?} after {} steps, AR {:.1}, fuel {:.1} t, CO2 {:.1} t",
            m.outcome, m.steps, m.ar, m.afc, m.co2_t
        );
    }
    let frame = a.out.join("frame.png");
    crate::env_cmd::render_png("case1", a.seed, 60, &frame)?;
    println!(
        "  observation channels and scene at step 60 of case1: {}",
        frame.display()
    );

    println!();
    println!("seaway demo, step 4/5: the traffic diffusion model (a short training run)");
    let dm = a.out.join("dm");
    let _ = std::fs::remove_dir_all(&dm);
    crate::traffic_cmd::train_quiet(&tracks, &dm, 32, 150, a.seed)?;
    let synth = a.out.join("generated.parquet");
    let q = crate::traffic_cmd::sample_and_eval(&dm, 100, &synth, a.seed)?;
    println!(
        "  150 steps on {} windows of 32 points; 100 generated tracks: {}",
        q.1,
        synth.display()
    );
    println!(
        "  against held-out vessels: JSD SOG {:.3}, step {:.3}, turn {:.3}, density {:.3}; on land {:.3}",
        q.0.jsd_sog, q.0.jsd_step, q.0.jsd_turn, q.0.jsd_density, q.0.land_fraction.unwrap_or(f64::NAN)
    );

    println!();
    println!("seaway demo, step 5/5: CRL (PPO with the curriculum) on case1 (a short run)");
    let run = a.out.join("run-crl");
    let _ = std::fs::remove_dir_all(&run);
    let cfg = seaway_learn::train::new_run_config(
        "ppo",
        seaway_sim::scenario::Scenario::named("case1")?,
        true,
        16,
        a.seed,
        seaway_learn::train::default_nav_config("ppo")?,
    )?;
    std::fs::create_dir_all(&run)?;
    seaway_core::io::write_atomic(run.join("config.json"), &serde_json::to_vec_pretty(&cfg)?)?;
    let st = seaway_learn::train::train(&run, false, &mut ())?;
    let r = seaway_learn::train::load_run(&run)?;
    let eps = seaway_learn::train::evaluate(&r.agent, world_case1()?, &[0, 1], omega_f)?;
    println!(
        "  {} episodes, {} env steps in {:.0} s; greedy policy on 2 seeds: {}",
        st.episodes_finished.min(16),
        st.env_steps,
        st.wall_s,
        eps.iter()
            .map(|m| format!("{:?} (AR {:.1})", m.outcome, m.ar))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "  run folder: {} (the default budget: seaway train --scenario case1 --episodes 1000)",
        run.display()
    );
    println!();
    println!("The report is not built yet. Look further with:");
    println!("  seaway ais stats {}", tracks.display());
    println!("  seaway fuel compare --data {}", records.display());
    println!("  seaway eval --policy planner --scenario case2 --seeds 5");
    println!("  seaway train --scenario case1 --episodes 1000 --out runs/crl-case1");
    Ok(())
}

fn world_case1() -> Result<std::sync::Arc<seaway_sim::env::World>> {
    Ok(seaway_sim::env::World::new(
        seaway_sim::scenario::Scenario::named("case1")?,
    )?)
}
