//! The report (HTML and Markdown) from `metrics.json`: Table 1, the case tables, the ablation,
//! the traffic model's quality, and the paper's findings checked against the run.

use crate::figures::case_map;
use crate::figures::curves_figure;
use crate::figures::traffic_figure;
use crate::methods::ABLATION;
use crate::plan::ExperimentConfig;
use crate::CaseResult;
use seaway_report::figure::Figure;
use seaway_report::figure::Item;
use seaway_report::figure::GREY;
use seaway_report::figure::PALETTE;
use seaway_report::Block;
use seaway_report::Report;
use seaway_report::Section;
use seaway_report::Table;
use serde_json::Value;
use std::path::Path;

/// "mean ± sd" with `p` decimals, "–" where there is nothing to average.
pub fn fmt_stat(v: &Value, p: usize) -> String {
    match (v["mean"].as_f64(), v["sd"].as_f64()) {
        (Some(m), Some(s)) => format!("{m:.p$} ± {s:.p$}"),
        _ => "–".into(),
    }
}

pub(crate) fn fmt_num(v: &Value, p: usize) -> String {
    v.as_f64()
        .map(|x| format!("{x:.p$}"))
        .unwrap_or_else(|| "–".into())
}

/// Columns of the case tables: (metrics.json key, heading, decimals).
pub(crate) const CASE_COLUMNS: [(&str, &str, usize); 10] = [
    ("ar", "AR", 2),
    ("afc", "AFC (t)", 2),
    ("fuel_above_planner_pct", "arrivals' fuel vs planner (%)", 1),
    ("fuel_above_optimal_pct", "arrivals' fuel vs optimal (%)", 1),
    ("ass", "ASS", 2),
    ("arrival_rate", "arrival rate", 2),
    ("arrival_vs_deadline_min", "arrival vs deadline (min)", 1),
    ("co2_t", "CO2 (t)", 2),
    ("min_cpa_nm", "closest approach (nm)", 2),
    ("close_quarters", "close-quarters situations", 2),
];

/// A table whose rows are `metrics.json` objects and whose columns are (key, heading,
/// decimals), each cell formatted by `cell(row, key, decimals)`.
pub(crate) fn value_table<'a>(
    id: &str,
    caption: &str,
    cols: &[(&str, &str, usize)],
    rows: impl Iterator<Item = (String, &'a Value)>,
    cell: fn(&Value, &str, usize) -> String,
) -> Table {
    Table {
        id: id.into(),
        caption: caption.into(),
        row_heading: "method".into(),
        columns: cols
            .iter()
            .map(|c| (c.0.to_string(), c.1.to_string()))
            .collect(),
        rows: rows
            .map(|(k, v)| (k, cols.iter().map(|c| cell(v, c.0, c.2)).collect()))
            .collect(),
    }
}

/// A case-table cell: the `{"mean", "sd"}` at `col`.
pub(crate) fn stat_cell(row: &Value, col: &str, p: usize) -> String {
    match &row[col] {
        Value::Number(n) => format!("{:+.p$}", n.as_f64().unwrap_or(f64::NAN)),
        v => fmt_stat(v, p),
    }
}

/// A number at `col`; "mean ± sd" where the row holds a mean over `n` > 1 splits with its sd
/// as `COL_std` (Table 1).
pub(crate) fn num_cell(row: &Value, col: &str, p: usize) -> String {
    match (row[col].as_f64(), row[format!("{col}_std")].as_f64()) {
        (Some(m), Some(s)) if row["n"].as_u64().is_some_and(|n| n > 1) => {
            format!("{m:.p$} ± {s:.p$}")
        }
        _ => fmt_num(&row[col], p),
    }
}

/// Text at `col`, and booleans as yes / no ("–" for null).
pub(crate) fn text_cell(row: &Value, col: &str, _: usize) -> String {
    match &row[col] {
        Value::String(s) => s.clone(),
        Value::Bool(true) => "yes".into(),
        Value::Bool(false) => "no".into(),
        _ => "–".into(),
    }
}

pub(crate) fn case_table(
    id: &str,
    caption: &str,
    rows: &serde_json::Map<String, Value>,
    order: &[String],
) -> Table {
    value_table(
        id,
        caption,
        &CASE_COLUMNS,
        order
            .iter()
            .filter_map(|k| rows.get(k).map(|v| (k.clone(), v))),
        stat_cell,
    )
}

/// The report: set-up, Table 1 and the environment's fuel rate, one section per case, the
/// ablation, the traffic model, and the paper's findings.
pub(crate) fn build_report(
    cfg: &ExperimentConfig,
    metrics: &Value,
    fuel: &Value,
    traffic: &Value,
    cases: &[CaseResult],
    out: &Path,
) -> Report {
    let mut sections = vec![setup_section(cfg, metrics)];
    sections.extend(navigator_section(metrics));
    sections.push(fuel_section(cfg, metrics, fuel));
    sections.extend(case_sections(cfg, metrics, cases));
    sections.extend(ablation_section(metrics));
    sections.push(traffic_section(cfg, metrics, traffic, out));
    sections.push(paper_section(&metrics["paper"]));
    Report {
        title: cfg.title.clone(),
        sections,
    }
}

/// What ran, on what, and how long each stage took.
fn setup_section(cfg: &ExperimentConfig, metrics: &Value) -> Section {
    let a = &cfg.agents;
    let stage = &metrics["meta"]["stage_wall_s"];
    Section {
        title: "Set-up".into(),
        blocks: vec![Block::Text(format!(
            "Agents: {} on {}, {} training episodes each, training seeds {:?}, each greedy policy evaluated on {} traffic realisations that training never met (seeds from 1000000, at ω_f); mean ± sd over all evaluation episodes of all training seeds. Environment fuel model: {}. Traffic: {}. This invocation took {:.0} s on {} threads of {} ({} cores); the stages' own times, over every invocation that did their work: fuel models {:.0} s, diffusion model {:.0} s, training runs {:.0} s in all ({} at a time). Every number here is in `metrics.json`; the resolved plan is `config.json`.",
            a.methods.join(", "),
            a.cases.join(", "),
            a.episodes,
            a.seeds,
            a.eval_seeds,
            if a.fuel_model { "the GBDT of Table 1 (`fuel/gbdt.json`)" } else { "the physics formula" },
            if a.generated_vessels > 0 {
                format!("{} of the vessels present at a time are the diffusion model's samples (`traffic/generated.parquet`), the rest the embedded traffic", a.generated_vessels)
            } else {
                "the embedded traffic".into()
            },
            metrics["meta"]["wall_s"].as_f64().unwrap_or(0.0),
            metrics["meta"]["threads"],
            metrics["meta"]["machine"]["cpu"].as_str().unwrap_or("an unknown CPU"),
            metrics["meta"]["machine"]["cores"],
            stage["fuel"].as_f64().unwrap_or(0.0),
            stage["traffic"].as_f64().unwrap_or(0.0),
            stage["training_runs"].as_f64().unwrap_or(0.0),
            stage["jobs"],
        ) + &core_use_text(metrics))],
    }
}

/// How much of the cores' time the invocation left idle (`meta.core_use`), if measured.
fn core_use_text(metrics: &Value) -> String {
    let m = &metrics["meta"];
    let u = &m["core_use"];
    let cores = m["machine"]["cores"].as_f64().unwrap_or(1.0);
    let Some(idle) = u["idle_core_s"].as_f64() else {
        return String::new();
    };
    let all = cores * m["wall_s"].as_f64().unwrap_or(0.0);
    let mut t = format!(
        " Idle core-time: {idle:.0} of its {all:.0} core-seconds ({:.0} %)",
        100.0 * idle / all.max(1e-9)
    );
    if let (Some(wi), Some(ww)) = (
        u["workers_idle_core_s"].as_f64(),
        u["workers_wall_s"].as_f64(),
    ) {
        t += &format!(
            ", {wi:.0} of {:.0} ({:.0} %) while the training runs went in worker processes",
            cores * ww,
            100.0 * wi / (cores * ww).max(1e-9)
        );
    }
    t + "."
}

/// Table 1, the GBDT's scatter, and the fuel rate the environment charges at each speed.
fn fuel_section(cfg: &ExperimentConfig, metrics: &Value, fuel: &Value) -> Section {
    // Table 1.
    let fm = metrics["fuel"].as_object().cloned().unwrap_or_default();
    let fuel_cols = [
        ("mae", "MAE (t/h)", 4),
        ("rmse", "RMSE (t/h)", 4),
        ("r2", "R²", 4),
        ("fit_s", "fit (s)", 2),
        ("predict_s", "predict (s)", 3),
    ];
    let mut fb = vec![
        Block::Text(format!(
            "{} generated vessels over {} days (`fuel/records.csv`); test = {} (train {}, validation {}, test {} rows){}.",
            cfg.fuel.vessels,
            cfg.fuel.days,
            cfg.fuel.split.describe(),
            fuel["split"]["train"],
            fuel["split"]["valid"],
            fuel["split"]["test"],
            if cfg.fuel.tune { "; each model's capacity chosen on the validation split" } else { "" }
        )),
        Block::Table(value_table(
            "fuel",
            &if cfg.fuel.repeats > 1 {
                format!(
                    "Table 1: fuel consumption models on the test split (mean ± sd over {} splits)",
                    cfg.fuel.repeats
                )
            } else {
                "Table 1: fuel consumption models on the test split".into()
            },
            &fuel_cols,
            // The plan's order (the paper's Table 1 lists svr, mlp, et, lgbm, rf, gbdt).
            cfg.fuel
                .models
                .iter()
                .filter_map(|k| fm.get(k).map(|v| (k.clone(), v))),
            num_cell,
        )),
    ];
    let mut sc = Figure::new(
        "fuel-scatter",
        "GBDT: predicted against actual fuel rate (test split)",
        "actual (t/h)",
        "predicted (t/h)",
    );
    let pts: Vec<[f64; 2]> = fuel["scatter"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| Some([p[0].as_f64()?, p[1].as_f64()?]))
        .collect();
    let hi = pts.iter().flat_map(|p| [p[0], p[1]]).fold(0.0f64, f64::max);
    sc.items.push(Item::Line {
        pts: vec![[0.0, 0.0], [hi, hi]],
        color: GREY,
        width: 1.0,
        label: Some("y = x".into()),
    });
    sc.items.push(Item::Points {
        pts,
        color: PALETTE[0],
        radius: 1.5,
        label: Some("test rows".into()),
    });
    sc.fit_ranges(0.03);
    sc.width = 560;
    sc.height = 480;
    fb.push(Block::Figure(sc, "fuel_scatter".into()));
    let curve = &metrics["meta"]["env_fuel_speed_curve"];
    if let Some(rows) = curve["rows"].as_array() {
        let cols = [
            ("model_mt_per_h", "environment's model (t/h)", 3),
            ("physics_mt_per_h", "physics formula (t/h)", 3),
        ];
        let mut t = value_table(
            "env_fuel",
            &format!(
                "The fuel rate the environment charges the own ship sailing steadily from the start of {} (5 h, no turning)",
                curve["scenario"].as_str().unwrap_or("the first case")
            ),
            &cols,
            rows.iter()
                .map(|r| (format!("{:.1}", r["stw_kn"].as_f64().unwrap_or(f64::NAN)), r)),
            num_cell,
        );
        t.row_heading = "STW (kn)".into();
        fb.push(Block::Table(t));
    }
    Section {
        title: "Fuel consumption model".into(),
        blocks: fb,
    }
}

/// Per case: its table of methods, its map and its training curves.
fn case_sections(cfg: &ExperimentConfig, metrics: &Value, cases: &[CaseResult]) -> Vec<Section> {
    let a = &cfg.agents;
    let mut sections = Vec::new();
    let order: Vec<String> = a
        .methods
        .iter()
        .cloned()
        .chain(seaway_sim::policy::Reference::ALL.map(|r| r.name().to_string()))
        .collect();
    for (i, c) in cases.iter().enumerate() {
        let rows = metrics[&c.key].as_object().cloned().unwrap_or_default();
        let s = &c.world.scenario;
        let mut blocks = vec![
            Block::Text(format!(
                "From {:.2}°N {:.2}°E to {:.2}°N {:.2}°E, window {} h from {}. Reference policies: `straight` steers at the destination at the speed the deadline needs; `planner` follows a land-avoiding route at that speed; `optimal` sails the least-fuel plan (`seaway route plan`: track and speed schedule in this world's currents, costed with its fuel model), all three without traffic avoidance. Fuel vs planner and vs optimal: the row's mean AFC against theirs, per cent (against `optimal`, the sustainability gap).",
                s.from().lat_deg, s.from().lon_deg, s.to().lat_deg, s.to().lon_deg, s.time.window_h, s.time.start
            )),
            Block::Table(case_table(&c.key, &format!("Table {}: methods on {}", i + 2, c.key), &rows, &order)),
        ];
        blocks.push(Block::Figure(case_map(c), format!("{}_map", c.key)));
        if c.rows.iter().any(|r| !r.curves.is_empty()) {
            blocks.push(Block::Figure(
                curves_figure(c),
                format!("{}_training", c.key),
            ));
        }
        sections.push(Section {
            title: format!("Instance {}", c.key),
            blocks,
        });
    }
    sections
}

/// Table 5: CRL with and without the curriculum (and with potential-based progress).
fn ablation_section(metrics: &Value) -> Option<Section> {
    let ab = metrics["ablation"].as_object().cloned().unwrap_or_default();
    if ab.is_empty() {
        return None;
    }
    let mut rows = serde_json::Map::new();
    let mut ord = Vec::new();
    for (case, v) in &ab {
        for m in ABLATION {
            if let Some(s) = v.get(m) {
                let k = format!("{case}.{m}");
                rows.insert(k.clone(), s.clone());
                ord.push(k);
            }
        }
    }
    let mut caption = String::from("Table 5: CRL against CRL w/o CL (ω fixed at ω_f)");
    if ord.iter().any(|k| k.ends_with(".crl_potential")) {
        caption.push_str(
            " and CRL trained with potential-based progress (g = d_pre − γ·d_cur, γ the \
                 agent's; judged by the paper's reward)",
        );
    }
    Some(Section {
        title: "Ablation: CRL with and without the curriculum".into(),
        blocks: vec![Block::Table(case_table("ablation", &caption, &rows, &ord))],
    })
}

/// The traffic diffusion model's quality against held-out tracks, with its samples drawn.
fn traffic_section(
    cfg: &ExperimentConfig,
    metrics: &Value,
    traffic: &Value,
    out: &Path,
) -> Section {
    let tm = &metrics["traffic"];
    let tcols = [
        ("jsd_sog", "JSD SOG", 3),
        ("jsd_step", "JSD step", 3),
        ("jsd_turn", "JSD turn", 3),
        ("jsd_density", "JSD density", 3),
        ("land_fraction", "on land", 3),
        ("nn_dist_nm", "NN distance to training (nm)", 2),
    ];
    let lanes = match tm["lane_margin_nm"].as_f64() {
        Some(m) => format!(" Samples kept within {m:.2} nm of the training lanes."),
        None => String::new(),
    };
    let mut tb = vec![
        Block::Text(format!(
            "DDPM over trajectories of {} points, trained {} steps on {} vessels of embedded synthetic traffic; {} held out by vessel.{lanes} Lower JSD is better; generated tracks should not sit closer to the training set than held-out real tracks do (held-out NN distance {} nm).",
            cfg.traffic.len, cfg.traffic.steps, traffic["train_tracks"], traffic["heldout_tracks"], fmt_num(&tm["heldout_nn_dist_nm"], 2)
        )),
        Block::Table(value_table(
            "traffic",
            "Traffic diffusion model: quality against held-out tracks",
            &tcols,
            ["generated", "random_walk", "replay"]
                .iter()
                .filter(|k| !tm[**k].is_null())
                .map(|k| (k.to_string(), &tm[*k])),
            num_cell,
        )),
    ];
    if let Some(f) = traffic_figure(&out.join("traffic")) {
        tb.push(Block::Figure(f, "traffic_tracks".into()));
    }
    Section {
        title: "Traffic diffusion model".into(),
        blocks: tb,
    }
}

/// seaway's navigator beside the two voyages it must beat, and its claims judged (`metrics.json`
/// key `navigator`); none in a plan without `pilot`.
fn navigator_section(metrics: &Value) -> Option<Section> {
    use crate::navigator::NAVIGATOR;
    let claims = &metrics["navigator"];
    if claims.is_null() {
        return None;
    }
    let mut cases: Vec<&String> = metrics
        .as_object()?
        .keys()
        .filter(|k| metrics[k.as_str()][NAVIGATOR].is_object())
        .collect();
    cases.sort();
    let cols = [
        ("afc_arrived", "AFC of arrivals (t)"),
        ("fuel_above_planner_pct", "vs planner (%)"),
        ("fuel_above_optimal_pct", "vs optimal (%)"),
        ("arrived", "arrived"),
        ("arrival_window_min", "arrival vs deadline (min)"),
        ("close_quarters", "close-quarters situations"),
        ("min_cpa_nm", "closest approach (nm)"),
        ("min_cpa_worst_nm", "closest of all (nm)"),
        ("casualties", "collisions, groundings"),
        ("ar", "AR"),
    ];
    let cell = |r: &Value, k: &str| -> String {
        let count = |o: &str| r["outcomes"][o].as_u64().unwrap_or(0);
        match k {
            "arrived" => format!("{} of {}", count("arrival"), r["episodes"]),
            "casualties" => format!("{}, {}", count("collision"), count("grounding")),
            "arrival_window_min" => match r[k].as_array().map(|w| (w[0].as_f64(), w[1].as_f64())) {
                Some((Some(lo), Some(hi))) => format!("{lo:+.0} to {hi:+.0}"),
                _ => "–".into(),
            },
            "min_cpa_worst_nm" => fmt_num(&r[k], 2),
            "fuel_above_planner_pct" | "fuel_above_optimal_pct" => stat_cell(r, k, 1),
            _ => stat_cell(r, k, 2),
        }
    };
    let mut rows = Vec::new();
    for c in &cases {
        for who in [NAVIGATOR, "planner", "optimal"] {
            let r = &metrics[c.as_str()][who];
            if r.is_object() {
                rows.push((
                    format!("{c}.{who}"),
                    cols.iter().map(|k| cell(r, k.0)).collect(),
                ));
            }
        }
    }
    let table = Table {
        id: "navigator".into(),
        caption: "seaway's navigator (pilot) against the planner and the least-fuel plan, on the same held-out traffic".into(),
        row_heading: "case.method".into(),
        columns: cols.iter().map(|c| (c.0.to_string(), c.1.to_string())).collect(),
        rows,
    };
    let ct = id_table(
        "navigator_claims",
        "The navigator's claims, judged on this run",
        &["claim", "here", "holds", "clear"],
        &claims["claims"],
    );
    // What one run costs, against the paper's CRL on the same case.
    let span = |v: &Value| -> Option<String> {
        let w: Vec<f64> = v.as_array()?.iter().filter_map(Value::as_f64).collect();
        let lo = w.iter().copied().reduce(f64::min)?;
        let hi = w.iter().copied().reduce(f64::max)?;
        Some(if (hi - lo).abs() < 0.5 {
            format!("{lo:.0} s")
        } else {
            format!("{lo:.0}–{hi:.0} s")
        })
    };
    let times: Vec<String> = cases
        .iter()
        .filter_map(|c| {
            let me = span(&metrics[c.as_str()][NAVIGATOR]["training_wall_s"])?;
            Some(match span(&metrics[c.as_str()]["crl"]["training_wall_s"]) {
                Some(crl) => format!("{c} {me} (CRL {crl})"),
                None => format!("{c} {me}"),
            })
        })
        .collect();
    let times = if times.is_empty() {
        String::new()
    } else {
        format!(
            " Its training runs took {} (`training_wall_s`), with the same episode budget as every method.",
            times.join(", ")
        )
    };
    Some(Section {
        title: "seaway's navigator".into(),
        blocks: vec![
            Block::Text(format!(
                "`pilot` is PPO whose action corrects the least-fuel plan (`action.mode = \"plan\"`): the plan keeps the track, the speeds and the deadline, the agent learns when and how far to give way. Its training seeds' greedy policies and the two references sail the same held-out traffic realisations (not met in training); `planner` and `optimal` sail blind. {} of its {} claims that this run can judge hold. `clear`: the decisive gap exceeds its standard error over the evaluation episodes.{times}",
                claims["hold"], claims["judged"]
            )),
            Block::Table(table),
            Block::Table(ct),
        ],
    })
}

/// A text table of judged statements (`metrics.json`'s `paper.findings`, `navigator.claims`):
/// one row per element of `rows`, keyed by its `id`, with `cols` as they are.
fn id_table(id: &str, caption: &str, cols: &[&str], rows: &Value) -> Table {
    let cols: Vec<(&str, &str, usize)> = cols.iter().map(|c| (*c, *c, 0)).collect();
    let mut t = value_table(
        id,
        caption,
        &cols,
        rows.as_array()
            .into_iter()
            .flatten()
            .map(|r| (r["id"].as_str().unwrap_or("").to_string(), r)),
        text_cell,
    );
    t.row_heading = "id".into();
    t
}

/// The paper's findings against this run (`metrics.json` key `paper`).
pub(crate) fn paper_section(p: &Value) -> Section {
    let table = id_table(
        "paper",
        "The paper's findings, judged on this run",
        &["finding", "paper", "here", "agrees", "clear"],
        &p["findings"],
    );
    Section {
        title: "Against the paper".into(),
        blocks: vec![
            Block::Text(format!(
                "The findings the paper's text draws from its Tables 1–5 and its training-reward figure, each judged on this run: {} of {} that this run can judge agree. Absolute values do not compare (the paper's environment, reward scale and fuel data are not public), so each finding is an ordering. A voyage fails with a negative AR in the paper and with an arrival rate below one half here. `clear`: the decisive gap exceeds its standard error over the evaluation episodes (episodes of one training seed are not independent, so this is optimistic); the paper had one run per method and no spread.",
                p["agree"], p["judged"]
            )),
            Block::Table(table),
        ],
    }
}
