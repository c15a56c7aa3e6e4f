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
    let mut rec = Recorder {
        out,
        into,
        files: 0,
        bytes: 0,
    };
    rec.copy(Path::new("config.json"))?;
    rec.fuel_stage()?;
    rec.traffic_stage()?;
    // The runs trained to the plan's budget and evaluated.
    let runs = planned_runs(cfg, out)?;
    let mut finished = 0;
    for r in &runs {
        if trained_to(&r.dir, cfg.agents.episodes) && r.dir.join("evaluation.json").is_file() {
            rec.run(&r.dir)?;
            finished += 1;
        }
    }
    Ok(Packed {
        runs: finished,
        planned: runs.len(),
        files: rec.files,
        bytes: rec.bytes,
    })
}

/// Copies files of a results folder `out` into the record `into`, counting what it wrote.
struct Recorder<'a> {
    out: &'a Path,
    into: &'a Path,
    files: usize,
    bytes: u64,
}

impl Recorder<'_> {
    /// Writes `bytes` as `rel` in the record (atomically).
    fn put(&mut self, rel: &Path, bytes: &[u8]) -> Result<()> {
        let dst = self.into.join(rel);
        if let Some(d) = dst.parent() {
            seaway_core::io::create_folder(d)?;
        }
        write_atomic(&dst, bytes).with_context(|| format!("writing {}", dst.display()))?;
        self.files += 1;
        self.bytes += bytes.len() as u64;
        Ok(())
    }

    /// Copies `rel` of the results folder into the record, when it is there.
    fn copy(&mut self, rel: &Path) -> Result<()> {
        let src = self.out.join(rel);
        if src.is_file() {
            let b = std::fs::read(&src).with_context(|| format!("reading {}", src.display()))?;
            self.put(rel, &b)?;
        }
        Ok(())
    }

    /// The fuel stage: each model's comparison (kept as it finishes) and the stage's result.
    fn fuel_stage(&mut self) -> Result<()> {
        let fuel = Path::new("fuel");
        let mut names: Vec<String> = std::fs::read_dir(self.out.join(fuel))
            .map(|rd| {
                rd.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|n| n.starts_with("model-") && n.ends_with(".json"))
                    .collect()
            })
            .unwrap_or_default();
        names.extend(["stage.json".into(), "result.json".into()]);
        for n in &names {
            self.copy(&fuel.join(n))?;
        }
        Ok(())
    }

    /// The traffic stage: once finished, its result and what the agents and the report read;
    /// before that, the diffusion model's folder (its checkpoints resume the training).
    fn traffic_stage(&mut self) -> Result<()> {
        let traffic = Path::new("traffic");
        let out = self.out;
        if out.join(traffic).join("result.json").is_file() {
            for n in [
                "plan.json",
                "stage.json",
                "result.json",
                "generated.parquet",
            ] {
                self.copy(&traffic.join(n))?;
            }
            self.copy(&traffic.join("dm").join("heldout.parquet"))?;
        } else if out.join(traffic).join("dm").join("config.json").is_file() {
            self.copy(&traffic.join("plan.json"))?;
            for e in walk(&out.join(traffic).join("dm"))? {
                self.copy(e.strip_prefix(out)?)?;
            }
        }
        Ok(())
    }

    /// A finished run: its config, episodes, evaluation, latest state and log, and stamps.
    fn run(&mut self, dir: &Path) -> Result<()> {
        let rel = dir.strip_prefix(self.out)?;
        let ck = std::fs::read_to_string(dir.join("checkpoint"))?;
        for n in [
            "config.json",
            "episodes.csv",
            "evaluation.json",
            "checkpoint",
            TRAFFIC_STAMP,
        ] {
            self.copy(&rel.join(n))?;
        }
        self.copy(&rel.join(ck.trim()).join("state.json"))?;
        self.copy(&rel.with_extension("log"))?;
        // The fuel model's stamp: made from the run's copy, or (a run restored from a record)
        // the stamp it already has.
        match std::fs::read(dir.join("fuel_model.json")) {
            Ok(b) => self.put(&rel.join(FUEL_STAMP), checksum(&b).as_bytes()),
            Err(_) => self.copy(&rel.join(FUEL_STAMP)),
        }
    }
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
