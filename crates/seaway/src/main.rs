//! `seaway`: the command-line tool. A thin layer: parse, validate, call the library crates,
//! print. Every `--json` output is a stable interface documented in docs/guide.md.

mod ais_cmd;
mod demo;
mod env_cmd;
mod experiment_cmd;
mod fuel_cmd;
mod route_cmd;
mod traffic_cmd;
mod train_cmd;

use clap::{CommandFactory, Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "seaway", version, about = "Curriculum reinforcement learning for fuel-aware, safe ship navigation", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// AIS data: decode NMEA, import CSV/NMEA into clean tracks, summarise, generate default traffic.
    #[command(subcommand)]
    Ais(ais_cmd::AisCommand),
    /// Fuel consumption: generate operational records, train, evaluate, compare the paper's models.
    #[command(subcommand)]
    Fuel(fuel_cmd::FuelCommand),
    /// The navigation environment: currents at points, scene pictures, speed benchmark.
    #[command(subcommand)]
    Env(env_cmd::EnvCommand),
    /// The traffic diffusion model: train on tracks, sample new ones, judge their plausibility.
    #[command(subcommand)]
    Traffic(traffic_cmd::TrafficCommand),
    /// Weather routing: the least-fuel voyage in the scenario's world, and its benchmark.
    #[command(subcommand)]
    Route(route_cmd::RouteCommand),
    /// Evaluate a reference policy or a trained run on a scenario over several traffic seeds.
    Eval(env_cmd::EvalArgs),
    /// Train an agent on a scenario into a run folder (or resume one).
    Train(train_cmd::TrainArgs),
    /// Learning benchmarks.
    #[command(subcommand)]
    Bench(train_cmd::BenchCommand),
    /// The paper's experiments end to end from a plan (TOML): fuel models, diffusion model,
    /// every agent on every case with several seeds, reference policies, one report.
    Experiment(experiment_cmd::ExperimentArgs),
    /// The experiment pipeline on the embedded defaults with a small budget (about 4 minutes on 2 cores).
    Demo(demo::DemoArgs),
    /// The command-line reference as Markdown (what docs/cli.md holds).
    #[command(hide = true)]
    MarkdownHelp,
}

/// Keep freed memory in the process for reuse instead of handing it back to the kernel.
///
/// The learning code allocates and frees activation-sized buffers (megabytes) at every operation;
/// with glibc's defaults each one came back as fresh pages that the kernel zeroes and faults in,
/// about a fifth of a diffusion-model training step and a quarter of a PPO update
/// (docs/benchmarks.md). Allocations below 64 MiB now come from the heap, and up to 512 MiB of
/// free heap stays mapped. All threads share the main heap (one arena): the commands run on
/// rayon's threads (see `main`), and glibc's per-thread arenas, built of 64 MiB heaps that
/// shrink as soon as their top is free, gave the pages back and faulted them in again: 734,000
/// page faults and a tenth of a one-thread `bench ppo` in the kernel, against 84,000 with one
/// arena. Users' own `MALLOC_MMAP_THRESHOLD_` / `MALLOC_TRIM_THRESHOLD_` / `MALLOC_ARENA_MAX`
/// win.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        let set = |env: &str, param: libc::c_int, value: libc::c_int| {
            if std::env::var_os(env).is_none() {
                // SAFETY: mallopt only sets allocator parameters; called before any thread.
                unsafe {
                    libc::mallopt(param, value);
                }
            }
        };
        set("MALLOC_MMAP_THRESHOLD_", libc::M_MMAP_THRESHOLD, 64 << 20);
        set("MALLOC_TRIM_THRESHOLD_", libc::M_TRIM_THRESHOLD, 512 << 20);
        set("MALLOC_ARENA_MAX", libc::M_ARENA_MAX, 1);
    }
}

/// The command the arguments name.
fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Ais(c) => ais_cmd::run(c),
        Command::Fuel(c) => fuel_cmd::run(c),
        Command::Env(c) => env_cmd::run(c),
        Command::Traffic(c) => traffic_cmd::run(c),
        Command::Route(c) => route_cmd::run(c),
        Command::Eval(a) => env_cmd::eval(a),
        Command::Train(a) => train_cmd::run_train(a),
        Command::Bench(c) => train_cmd::run_bench(c),
        Command::Experiment(a) => experiment_cmd::run(a),
        Command::Demo(a) => demo::run(a),
        Command::MarkdownHelp => {
            let opts = clap_markdown::MarkdownOptions::new()
                .title("seaway command-line reference".into())
                .show_footer(false);
            print!(
                "{}",
                clap_markdown::help_markdown_command_custom(&Cli::command(), &opts)
            );
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    // Die quietly on a closed pipe (`seaway … | head`), as command-line tools do, instead of
    // panicking inside println!.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    keep_freed_memory();
    let cli = Cli::parse();
    // The command runs on a thread of rayon's pool, not beside it: every parallel loop then
    // starts from a worker, which keeps its share of the work and steals the rest, instead of
    // the main thread handing each loop over and sleeping until it is done. With the PPO
    // update's thousands of loops a second that handing over cost a tenth of a one-thread
    // training run in futex and sched_yield system calls (`strace -c`).
    let pool = rayon::ThreadPoolBuilder::new()
        .stack_size(16 << 20)
        .build_global();
    let res = match pool {
        Ok(()) => rayon::scope(move |_| run(cli)),
        Err(e) => Err(anyhow::anyhow!("cannot start the worker threads: {e}")),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // A closed pipe (`seaway ais decode … | head`) is not an error.
            if e.chain().any(|c| {
                c.downcast_ref::<std::io::Error>()
                    .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            }) {
                return ExitCode::SUCCESS;
            }
            eprintln!("error: {e}");
            // Errors that embed their cause in their own message ("path: reason") would print
            // the reason twice; a cause already said is left out.
            let mut said = e.to_string();
            for cause in e.chain().skip(1) {
                let c = cause.to_string();
                if !said.contains(&c) {
                    eprintln!("  caused by: {c}");
                }
                said = c;
            }
            ExitCode::FAILURE
        }
    }
}
