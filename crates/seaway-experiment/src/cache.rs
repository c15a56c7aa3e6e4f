//! Stage stamps and reuse: each stage's folder holds the settings it ran under, and a rerun
//! reuses it only when they match; runs are stamped with the fuel model and the generated
//! traffic they trained with, by content.

use anyhow::Context;
use anyhow::Result;
use seaway_core::io::write_atomic;
use seaway_sim::scenario::Scenario;
use serde_json::Value;
use std::path::Path;

/// Whether `dir` holds a finished stage run with exactly these settings; if it holds anything
/// else, it is cleared so the stage starts afresh.
pub(crate) fn stage_ready(dir: &Path, settings: &Value) -> Result<bool> {
    let p = dir.join("stage.json");
    if let Ok(t) = std::fs::read_to_string(&p) {
        if serde_json::from_str::<Value>(&t).ok().as_ref() == Some(settings)
            && dir.join("result.json").exists()
        {
            return Ok(true);
        }
    }
    Ok(false)
}

pub(crate) fn stage_finish(dir: &Path, settings: &Value, result: &Value) -> Result<()> {
    write_atomic(dir.join("result.json"), &serde_json::to_vec_pretty(result)?)?;
    write_atomic(
        dir.join("stage.json"),
        &serde_json::to_vec_pretty(settings)?,
    )?;
    Ok(())
}

pub(crate) fn read_result(dir: &Path) -> Result<Value> {
    let p = dir.join("result.json");
    let t = std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
    serde_json::from_str(&t).with_context(|| format!("{}: not JSON", p.display()))
}

/// A kept result file (`{"key": …, …}`) when it was written for `key`; anything else (missing,
/// unreadable, another key) means the work is to be done again.
pub(crate) fn read_keyed(path: &Path, key: &Value) -> Option<Value> {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        .filter(|v| v.get("key") == Some(key))
}

/// The file in a run folder that records which generated traffic the run trained with.
pub(crate) const TRAFFIC_STAMP: &str = "traffic.crc32";

/// The CRC-32 and length of the generated traffic file a scenario draws vessels from: the
/// traffic stage rewrites it when its settings change (say, `traffic.lanes`), and a run trained
/// on other traffic must not be reused.
pub(crate) fn generated_checksum(scenario: &Scenario) -> Result<Option<String>> {
    let Some(path) = &scenario.traffic.generated_path else {
        return Ok(None);
    };
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {path}"))?;
    Ok(Some(checksum(&bytes)))
}

/// The file in a packed run folder that records which fuel model the run trained with (the
/// pack leaves out the copy, `fuel_model.json`).
pub(crate) const FUEL_STAMP: &str = "fuel_model.crc32";

/// CRC-32 and length of a file's bytes, as the stamps write them.
pub(crate) fn checksum(bytes: &[u8]) -> String {
    format!("{:08x} {}", crc32fast::hash(bytes), bytes.len())
}

/// Whether the run folder trained with the fuel model at `model`: its copy of it, or (in a
/// packed run) its stamp of it.
pub(crate) fn same_fuel_model(dir: &Path, model: &Path) -> bool {
    let Ok(want) = std::fs::read(model) else {
        return false;
    };
    match std::fs::read(dir.join("fuel_model.json")) {
        Ok(have) => have == want,
        Err(_) => {
            std::fs::read_to_string(dir.join(FUEL_STAMP)).is_ok_and(|s| s.trim() == checksum(&want))
        }
    }
}

/// Whether the run folder trained with this generated traffic. A folder without the stamp
/// (written before seaway kept one) counts as the same, and is then held to the same path.
pub(crate) fn same_traffic(dir: &Path, want: Option<&str>) -> bool {
    match (std::fs::read_to_string(dir.join(TRAFFIC_STAMP)), want) {
        (Ok(have), Some(w)) => have.trim() == w,
        (Ok(_), None) => false,
        (Err(_), _) => true,
    }
}
