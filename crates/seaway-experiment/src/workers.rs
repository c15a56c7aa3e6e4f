//! Training runs in worker processes, `jobs` at a time: each a `seaway experiment --worker` of
//! the running binary, so every run keeps its own seeded generators and the results do not
//! depend on `jobs`.

use crate::methods::method;
use crate::plan::cores;
use crate::plan::ExperimentConfig;
use crate::runs::case_scenario;
use crate::runs::episodes_done;
use crate::runs::eval_seeds;
use crate::runs::evaluate_run;
use crate::runs::evaluated;
use crate::runs::planned_runs;
use crate::runs::train_agent;
use crate::runs::PlannedRun;
use crate::stages::env_fuel_model;
use anyhow::bail;
use anyhow::Context;
use anyhow::Result;
use seaway_core::progress::ProgressLine;
use seaway_sim::scenario::Scenario;
use std::path::Path;
use std::path::PathBuf;

/// Trains the plan's runs in `jobs` worker processes at a time (each a `seaway experiment
/// --worker` of this binary, so every run keeps its own seeded generators and gives the same
/// result as in one process); evaluation and the report follow in this process.
pub(crate) fn train_in_workers(
    cfg: &ExperimentConfig,
    out: &Path,
    jobs: usize,
    bar: &mut ProgressLine,
) -> Result<()> {
    let exe = std::env::current_exe().context("cannot find the seaway binary for the workers")?;
    let plan = out.join("config.json");
    let runs = planned_runs(cfg, out)?;
    let total = (runs.len() as u64 * cfg.agents.episodes).max(1);
    let threads = (cores() / jobs).max(1).to_string();
    let mut running: Vec<(usize, std::process::Child, PathBuf)> = Vec::new();
    let mut failed: Option<(String, PathBuf, std::process::ExitStatus)> = None;
    // Finished episodes per run, counted once, then again only while a worker writes them.
    let mut done: Vec<u64> = runs
        .iter()
        .map(|r| episodes_done(&r.dir).min(cfg.agents.episodes))
        .collect();
    let mut pending: std::collections::VecDeque<usize> =
        longest_first(&runs, &done, cfg.agents.episodes)?.into();
    loop {
        while failed.is_none() && running.len() < jobs {
            let Some(k) = pending.pop_front() else { break };
            let r = &runs[k];
            let log = r.dir.with_extension("log");
            std::fs::create_dir_all(log.parent().unwrap_or(out))?;
            // Appended to: a resumed run's log keeps what came before.
            let file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&log)
                .with_context(|| format!("cannot write {}", log.display()))?;
            let mut cmd = std::process::Command::new(&exe);
            cmd.arg("experiment")
                .arg("--config")
                .arg(&plan)
                .arg("--out")
                .arg(out)
                .arg("--worker")
                .arg(r.key())
                .stdin(std::process::Stdio::null())
                .stdout(file.try_clone()?)
                .stderr(file);
            if std::env::var_os("RAYON_NUM_THREADS").is_none() {
                cmd.env("RAYON_NUM_THREADS", &threads);
            }
            let child = cmd
                .spawn()
                .with_context(|| format!("cannot start a worker for {}", r.key()))?;
            running.push((k, child, log));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(500));
        let mut still = Vec::new();
        for (k, mut child, log) in running {
            let status = child.try_wait()?;
            // Counted after the check, so a run's last count follows its last episode.
            done[k] = episodes_done(&runs[k].dir).min(cfg.agents.episodes);
            match status {
                None => still.push((k, child, log)),
                Some(st) if st.success() => {}
                Some(st) => failed = failed.or(Some((runs[k].key(), log, st))),
            }
        }
        running = still;
        let episodes: u64 = done.iter().sum();
        let names: Vec<String> = running.iter().map(|(k, ..)| runs[*k].key()).collect();
        bar.show(
            0.20 + 0.78 * episodes as f64 / total as f64,
            &format!(
                "training {} runs, {jobs} at a time; {} waiting; now {}",
                runs.len(),
                pending.len(),
                names.join(", ")
            ),
        );
    }
    if let Some((key, log, st)) = failed {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let tail: Vec<&str> = text.lines().rev().take(8).collect();
        bail!(
            "training run {key} failed ({st}); its log {}:\n{}",
            log.display(),
            tail.into_iter().rev().collect::<Vec<_>>().join("\n")
        );
    }
    Ok(())
}

/// The order to start the runs in: the most work left first (longest-processing-time first),
/// so that the runs still going when the queue empties are the short ones and no core waits
/// long at the end for one long run. The work of a run is its episodes left times its
/// voyage's steps (the deadline's window over the step: case 2's 46 h voyage is twice case
/// 1's); ties keep the plan's order.
fn longest_first(runs: &[PlannedRun], done: &[u64], episodes: u64) -> Result<Vec<usize>> {
    let mut steps = std::collections::HashMap::new();
    let mut work = Vec::with_capacity(runs.len());
    for (r, &d) in runs.iter().zip(done) {
        let s = match steps.get(&r.case) {
            Some(&s) => s,
            None => {
                let t = Scenario::load(&r.case)?.time;
                let s = (t.window_h * 60.0 / t.step_min).max(1.0);
                steps.insert(r.case.clone(), s);
                s
            }
        };
        work.push(episodes.saturating_sub(d) as f64 * s);
    }
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by(|&a, &b| work[b].total_cmp(&work[a]));
    Ok(order)
}

/// CPU time of this process and of its waited-for children (the workers), s; `None` where the
/// platform does not say.
pub(crate) fn cpu_s() -> Option<f64> {
    #[cfg(unix)]
    {
        let used = |who| {
            // SAFETY: getrusage writes one rusage into the zeroed struct it is given.
            let mut u: libc::rusage = unsafe { std::mem::zeroed() };
            let ok = unsafe { libc::getrusage(who, &mut u) } == 0;
            let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
            ok.then(|| tv(u.ru_utime) + tv(u.ru_stime))
        };
        Some(used(libc::RUSAGE_SELF)? + used(libc::RUSAGE_CHILDREN)?)
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// `--worker case/method-sN`: trains that one run of the plan, nothing else.
pub fn run_worker(cfg: &ExperimentConfig, out: &Path, key: &str) -> Result<()> {
    let runs = planned_runs(cfg, out)?;
    let r = runs
        .iter()
        .find(|r| r.key() == key)
        .with_context(|| format!("--worker: `{key}` is not a run of the plan"))?;
    let me = method(&r.method)?;
    let scenario = case_scenario(cfg, out, &r.case)?;
    let fuel_model = env_fuel_model(cfg, out);
    let mut bar = ProgressLine::new();
    // A worker whose experiment process is gone stops (checkpoints are atomic, so a rerun
    // resumes it) rather than train on beside a rerun's own worker.
    #[cfg(unix)]
    let parent = std::os::unix::process::parent_id();
    train_agent(
        cfg,
        &r.dir,
        me,
        &scenario,
        r.seed,
        fuel_model.as_deref(),
        &mut |f, msg| {
            #[cfg(unix)]
            if std::os::unix::process::parent_id() != parent {
                eprintln!("{key}: the experiment process is gone; stopping");
                std::process::exit(130);
            }
            bar.show(f, &format!("{} {key}: {msg}", me.label))
        },
    )?;
    // The evaluation too, so the main process only reads it back. A run reused whole says
    // nothing: its log (appended to by every invocation) keeps only the work done. Training
    // moves the checkpoint, which the stored evaluation is keyed by.
    let seeds = eval_seeds(cfg);
    if !evaluated(&r.dir, &seeds) {
        bar.show(1.0, &format!("{key}: evaluating on {} seeds", seeds.len()));
        evaluate_run(&r.dir, &seeds)?;
        bar.done(&format!("{key} trained and evaluated"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(case: &str, method: &str) -> PlannedRun {
        PlannedRun {
            case: case.into(),
            method: method.into(),
            seed: 0,
            dir: PathBuf::from(format!("runs/{case}/{method}-s0")),
        }
    }

    /// The 46-h voyage's runs go first, a run nearly done last, equal work in plan order.
    #[test]
    fn the_runs_with_most_work_left_start_first() {
        let runs = [
            run("case1", "crl"),
            run("case3", "crl"),
            run("case1", "ddpg"),
            run("case2", "crl"),
            run("case2", "ddpg"),
        ];
        let done = [0, 0, 900, 0, 300];
        let order = longest_first(&runs, &done, 1000).unwrap();
        // case2/crl 1000·276, case2/ddpg 700·276, case1/crl and case3/crl 1000·126 (plan
        // order), case1/ddpg 100·126.
        assert_eq!(order, vec![3, 4, 0, 1, 2]);
    }

    #[test]
    fn cpu_time_is_measured_and_grows_with_work() {
        let Some(a) = cpu_s() else { return };
        let mut x = 0u64;
        for i in 0..30_000_000u64 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
        }
        std::hint::black_box(x);
        let b = cpu_s().expect("measured before, measured after");
        assert!(b > a, "{a} → {b}");
    }
}
