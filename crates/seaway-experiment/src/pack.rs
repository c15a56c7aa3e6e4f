//! The weight-free record of a results folder (`seaway experiment --pack`): every table's
//! inputs without what the plan regenerates or only training needs.

use crate::cache::checksum;
use crate::cache::FUEL_STAMP;
use crate::cache::TRAFFIC_STAMP;
use crate::plan::ExperimentConfig;
use crate::runs::planned_runs;
use crate::runs::trained_to;
use anyhow::bail;
use anyhow::Context;
use anyhow::Result;
use seaway_core::io::write_atomic;
use std::path::Path;
use std::path::PathBuf;

/// A run folder of a packed record: a checkpoint without weights.
pub(crate) fn is_packed(dir: &Path) -> bool {
    dir.join("checkpoint").exists() && !seaway_agents::train::has_weights(dir)
}

/// What [`pack`] wrote.
pub struct Packed {
    pub runs: usize,
    pub planned: usize,
    pub files: usize,
    pub bytes: u64,
}

/// `--pack`: the weight-free record of what `out` has finished, written into `into`. Left
/// out: what the plan regenerates from its seed (the fuel stage's records and environment
/// GBDT, which the stage fits again in minutes from the kept comparisons), the runs' copies
/// of the fuel model (a stamp of it stays), network weights and optimiser states, runs still
/// training, and the report itself (the next run of the plan writes it again).
pub fn pack(cfg: &ExperimentConfig, out: &Path, into: &Path) -> Result<Packed> {
    if !out.join("config.json").is_file() {
        bail!("{}: not a results folder (no config.json)", out.display());
    }
    seaway_core::io::create_folder(into)?;
    let (o, i) = (std::fs::canonicalize(out)?, std::fs::canonicalize(into)?);
    if i.starts_with(&o) || o.starts_with(&i) {
        bail!(
            "--pack {}: the record must lie outside the results folder {} (and not around it)",
            into.display(),
            out.display()
        );
    }
    let mut p = Packed {
        runs: 0,
        planned: 0,
        files: 0,
        bytes: 0,
    };
    let mut put = |rel: &Path, bytes: &[u8]| -> Result<()> {
        let dst = into.join(rel);
        if let Some(d) = dst.parent() {
            seaway_core::io::create_folder(d)?;
        }
        write_atomic(&dst, bytes).with_context(|| format!("writing {}", dst.display()))?;
        p.files += 1;
        p.bytes += bytes.len() as u64;
        Ok(())
    };
    let copy = |rel: &Path, put: &mut dyn FnMut(&Path, &[u8]) -> Result<()>| -> Result<()> {
        let src = out.join(rel);
        if src.is_file() {
            let b = std::fs::read(&src).with_context(|| format!("reading {}", src.display()))?;
            put(rel, &b)?;
        }
        Ok(())
    };
    copy(Path::new("config.json"), &mut put)?;
    // The fuel stage: each model's comparison (kept as it finishes) and the stage's result.
    let fuel = Path::new("fuel");
    let mut names: Vec<String> = std::fs::read_dir(out.join(fuel))
        .map(|rd| {
            rd.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with("model-") && n.ends_with(".json"))
                .collect()
        })
        .unwrap_or_default();
    names.extend(["stage.json".into(), "result.json".into()]);
    for n in &names {
        copy(&fuel.join(n), &mut put)?;
    }
    // The traffic stage: once finished, its result and what the agents and the report read;
    // before that, the diffusion model's folder (its checkpoints resume the training).
    let traffic = Path::new("traffic");
    if out.join(traffic).join("result.json").is_file() {
        for n in [
            "plan.json",
            "stage.json",
            "result.json",
            "generated.parquet",
        ] {
            copy(&traffic.join(n), &mut put)?;
        }
        copy(&traffic.join("dm").join("heldout.parquet"), &mut put)?;
    } else if out.join(traffic).join("dm").join("config.json").is_file() {
        copy(&traffic.join("plan.json"), &mut put)?;
        for e in walk(&out.join(traffic).join("dm"))? {
            copy(e.strip_prefix(out)?, &mut put)?;
        }
    }
    // The runs trained to the plan's budget and evaluated.
    let runs = planned_runs(cfg, out)?;
    p.planned = runs.len();
    let mut finished = 0;
    for r in &runs {
        if !trained_to(&r.dir, cfg.agents.episodes) || !r.dir.join("evaluation.json").is_file() {
            continue;
        }
        let rel = r.dir.strip_prefix(out)?;
        let ck = std::fs::read_to_string(r.dir.join("checkpoint"))?;
        for n in [
            "config.json",
            "episodes.csv",
            "evaluation.json",
            "checkpoint",
            TRAFFIC_STAMP,
        ] {
            copy(&rel.join(n), &mut put)?;
        }
        copy(&rel.join(ck.trim()).join("state.json"), &mut put)?;
        copy(&rel.with_extension("log"), &mut put)?;
        // The fuel model's stamp: made from the run's copy, or (a run restored from a record)
        // the stamp it already has.
        match std::fs::read(r.dir.join("fuel_model.json")) {
            Ok(b) => put(&rel.join(FUEL_STAMP), checksum(&b).as_bytes())?,
            Err(_) => copy(&rel.join(FUEL_STAMP), &mut put)?,
        }
        finished += 1;
    }
    p.runs = finished;
    Ok(p)
}

/// Every file under `dir`, depth first, in name order.
pub(crate) fn walk(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v = Vec::new();
    let mut rd: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .flatten()
        .map(|e| e.path())
        .collect();
    rd.sort();
    for p in rd {
        if p.is_dir() {
            v.extend(walk(&p)?);
        } else if p.is_file() {
            v.push(p);
        }
    }
    Ok(v)
}
