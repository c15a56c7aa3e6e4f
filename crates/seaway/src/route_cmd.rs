//! `seaway route …`: the least-fuel voyage (weather routing) and its benchmark.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use seaway_sim::env::World;
use seaway_sim::optimal::{plan_voyage, Objective, PlanOptions, TrackSource, VoyagePlan};
use seaway_sim::route::plan_route;
use std::path::{Path, PathBuf};

#[derive(Subcommand)]
pub enum RouteCommand {
    /// The least-fuel track and speed schedule from the scenario's start to its destination,
    /// arriving by the deadline, over water, in the scenario's currents, costed with the
    /// environment's fuel model.
    Plan(PlanArgs),
    /// Solve time, graph size and fuel of each case at several grid resolutions.
    Bench(RouteBenchArgs),
}

#[derive(Args, Clone)]
pub struct PlanFlags {
    /// A trained fuel model (from `seaway fuel train`); the physics formula otherwise.
    #[arg(long)]
    pub fuel_model: Option<PathBuf>,
    /// What to minimise: fuel (arriving by the deadline) or time (at top speed).
    #[arg(long, default_value = "fuel")]
    pub objective: String,
    /// The graph's cell, nm.
    #[arg(long, default_value_t = 3.0)]
    pub resolution_nm: f64,
    /// The graph's stencil radius: 2 gives 16 directions, 3 gives 32.
    #[arg(long, default_value_t = 3)]
    pub stencil: i64,
    /// Blocks of the speed schedule over the window.
    #[arg(long, default_value_t = 16)]
    pub speed_blocks: usize,
    /// The track: `best` (both of the others, keeping the cheaper voyage), `search` (the graph
    /// search and its refinement) or `planner` (the planner's land-avoiding route, fixed; only
    /// the speeds are planned).
    #[arg(long, default_value = "best")]
    pub track: String,
}

#[derive(Args)]
pub struct PlanArgs {
    #[arg(long, default_value = "case1")]
    pub scenario: String,
    #[command(flatten)]
    pub flags: PlanFlags,
    /// Write every step of the plan as CSV (and the plan with its options as JSON beside it).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct RouteBenchArgs {
    /// Scenarios, comma-separated.
    #[arg(long, default_value = "case1,case2,case3")]
    pub scenarios: String,
    /// Grid resolutions, nm, comma-separated.
    #[arg(long, default_value = "6,3,1.5")]
    pub resolutions: String,
    #[arg(long)]
    pub fuel_model: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(c: RouteCommand) -> Result<()> {
    match c {
        RouteCommand::Plan(a) => plan(a),
        RouteCommand::Bench(a) => bench(a),
    }
}

/// The options the flags say, for `world`.
pub fn options(world: &World, f: &PlanFlags) -> Result<PlanOptions> {
    let objective = Objective::parse(&f.objective)
        .with_context(|| format!("--objective: `{}` is not fuel or time", f.objective))?;
    let (fixed_track, try_planner_track) = match f.track.as_str() {
        "best" => (None, true),
        "search" => (None, false),
        "planner" => (
            Some(
                plan_route(&world.scenario, &world.mask, 0.05, 1)
                    .context("--track planner: the planner finds no sea route")?,
            ),
            false,
        ),
        t => bail!("--track: `{t}` is not best, search or planner"),
    };
    if f.speed_blocks == 0 {
        bail!("--speed-blocks must be at least 1");
    }
    Ok(PlanOptions {
        objective,
        resolution_nm: f.resolution_nm,
        stencil: f.stencil,
        fixed_track,
        try_planner_track,
        speed_blocks: f.speed_blocks,
        ..PlanOptions::default()
    })
}

fn plan(a: PlanArgs) -> Result<()> {
    let world = crate::env_cmd::load_world(&a.scenario, a.flags.fuel_model.as_deref())?;
    let opts = options(&world, &a.flags)?;
    let p =
        plan_voyage(&world, &opts).with_context(|| format!("planning {}", world.scenario.name))?;
    if let Some(out) = &a.out {
        write_plan(out, &p, &a)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&p)?);
        return Ok(());
    }
    print_plan(&p);
    if let Some(out) = &a.out {
        println!("wrote {} ({} steps)", out.display(), p.steps.len());
    }
    Ok(())
}

fn print_plan(p: &VoyagePlan) {
    println!(
        "{}: least {} plan, {:.3} t fuel ({:.2} t CO2), {:.1} nm, mean STW {:.2} kn, arrives {} ({:+.0} min against the deadline {})",
        p.scenario,
        match p.objective {
            Objective::Fuel => "fuel",
            Objective::Time => "time",
        },
        p.fuel_t,
        p.co2_t,
        p.distance_nm,
        p.mean_stw_kn,
        p.arrival,
        p.arrival_vs_deadline_min,
        p.deadline
    );
    if let Some(g) = &p.graph {
        println!(
            "graph: {} nodes, {} edges ({} directions, {} nm cells), {} searches, {} nodes expanded, {:.2} s",
            g.nodes, g.edges, g.directions, g.resolution_nm, g.searches, g.expanded, g.solve_s
        );
    }
    let track = match p.track {
        TrackSource::Search => "searched",
        TrackSource::Planner => "the planner's route, speeds planned",
        TrackSource::PlannerVoyage => "the planner's own voyage (nothing cheaper found)",
        TrackSource::Given => "given, speeds planned",
    };
    let c = &p.candidates;
    let tried: Vec<String> = [
        ("searched track", c.searched),
        ("planner's route", c.planner_track),
        ("planner's voyage", c.planner_voyage),
    ]
    .iter()
    .filter_map(|(k, v)| v.map(|v| format!("{k} {v:.3}")))
    .collect();
    println!("track: {track} (tried: {})", tried.join(", "));
    println!(
        "refinement: {} candidates, {} voyages sailed, {:.2} s; solved in {:.2} s",
        p.refine.evaluations, p.refine.voyages, p.refine_s, p.solve_s
    );
    println!("waypoint  lat       lon        time                  STW kn  dist nm  fuel t");
    for (i, w) in p.waypoints.iter().enumerate() {
        println!(
            "{:>8}  {:>8.4}  {:>9.4}  {}  {:>6.2}  {:>7.1}  {:>6.3}",
            i, w.lat_deg, w.lon_deg, w.time, w.stw_kn, w.distance_nm, w.fuel_t
        );
    }
}

/// The steps as CSV at `out`, and the plan with the options that made it as JSON beside it.
fn write_plan(out: &Path, p: &VoyagePlan, a: &PlanArgs) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for s in &p.steps {
        w.serialize(s)?;
    }
    let bytes = w.into_inner().context("writing the plan's CSV")?;
    seaway_core::io::write_atomic(out, &bytes)
        .with_context(|| format!("writing {}", out.display()))?;
    let doc = serde_json::json!({
        "scenario": a.scenario,
        "fuel_model": a.flags.fuel_model.as_ref().map(|p| p.display().to_string()),
        "objective": a.flags.objective,
        "resolution_nm": a.flags.resolution_nm,
        "stencil": a.flags.stencil,
        "speed_blocks": a.flags.speed_blocks,
        "track": a.flags.track,
        "plan": p,
    });
    let js = out.with_extension("json");
    seaway_core::io::write_atomic(&js, serde_json::to_string_pretty(&doc)?.as_bytes())
        .with_context(|| format!("writing {}", js.display()))?;
    Ok(())
}

fn bench(a: RouteBenchArgs) -> Result<()> {
    let res: Vec<f64> = a
        .resolutions
        .split(',')
        .map(|r| {
            r.trim()
                .parse::<f64>()
                .with_context(|| format!("--resolutions: `{r}` is not a number"))
        })
        .collect::<Result<_>>()?;
    let m = seaway_experiment::metrics::machine();
    let machine = format!("{} ({} logical cores, {})", m.cpu, m.cores, m.arch);
    let mut rows = Vec::new();
    for sc in a.scenarios.split(',').map(str::trim) {
        let world = crate::env_cmd::load_world(sc, a.fuel_model.as_deref())?;
        for &r in &res {
            let opts = PlanOptions {
                resolution_nm: r,
                ..PlanOptions::default()
            };
            let p = plan_voyage(&world, &opts).with_context(|| format!("planning {sc}"))?;
            let g = p.graph.expect("a searched track");
            // The searched track's own fuel, to show it converge with the grid.
            let searched = p.candidates.searched.unwrap_or(f64::NAN);
            let row = serde_json::json!({
                "scenario": sc,
                "resolution_nm": r,
                "nodes": g.nodes,
                "edges": g.edges,
                "expanded": g.expanded,
                "graph_s": g.solve_s,
                "refine_s": p.refine_s,
                "solve_s": p.solve_s,
                "graph_fuel_t": g.fuel_t,
                "fuel_t": p.fuel_t,
                "track": p.track,
                "searched_fuel_t": searched,
                "arrival_vs_deadline_min": p.arrival_vs_deadline_min,
            });
            if !a.json {
                println!(
                    "{sc} at {r} nm: {} nodes, {} edges, graph {:.2} s + refinement {:.2} s = {:.2} s; fuel {:.3} t along the {} track (searched track {:.3} t, graph's estimate {:.3} t), arrival {:+.0} min",
                    g.nodes, g.edges, g.solve_s, p.refine_s, p.solve_s, p.fuel_t,
                    match p.track {
                        TrackSource::Planner => "planner's",
                        TrackSource::PlannerVoyage => "planner policy's",
                        _ => "searched",
                    },
                    searched, g.fuel_t, p.arrival_vs_deadline_min
                );
            }
            rows.push(row);
        }
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"machine": machine, "threads": rayon::current_num_threads(), "runs": rows})
            )?
        );
    } else {
        println!(
            "machine: {machine}, {} threads",
            rayon::current_num_threads()
        );
    }
    Ok(())
}
