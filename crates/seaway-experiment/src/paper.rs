//! The paper's Tables 1–5 (`docs/design/paper.md`, the paper's tables `tab1`–`tab4`
//! and `ablation`) and the findings its text draws from them, each checked against a run's
//! `metrics.json`: where the open reproduction agrees with the paper and where it does not.
//!
//! Absolute values do not compare (the paper's environment, reward scale and fuel data are not
//! public), so the findings are orderings: who is best, who beats whom, who fails. A failure is
//! the paper's negative AR there and an arrival rate below one half here. Where the run has
//! several evaluation episodes, a finding's decisive gap is also set against its standard error
//! (`clear`), which the paper, with one run per method, could not do.

use serde_json::{json, Value};

/// Table 1: (model, MAE, RMSE, R²) with R² as a fraction (the paper prints LightGBM's as 0.8560
/// and the others in per cent).
pub const TABLE1: [(&str, f64, f64, f64); 6] = [
    ("svr", 0.4529, 0.7050, 0.4501),
    ("mlp", 0.2440, 0.4916, 0.7706),
    ("et", 0.2116, 0.4033, 0.8456),
    ("lgbm", 0.2015, 0.3895, 0.8560),
    ("rf", 0.1752, 0.3832, 0.8606),
    ("gbdt", 0.1802, 0.3827, 0.8610),
];

/// One method's row of Tables 2–4: (method, AR, AFC, ASS).
pub type CaseRow = (&'static str, f64, f64, f64);

/// Tables 2–4: per case, its four methods' rows.
pub const CASES: [(&str, [CaseRow; 4]); 3] = [
    (
        "case1",
        [
            ("cl_abddqn", 155.527, 20.509, 1.466),
            ("cl_a2c", -82.034, 13.092, 7.501),
            ("ddpg", 150.424, 33.533, 1.84),
            ("crl", 154.018, 18.015, 0.888),
        ],
    ),
    (
        "case2",
        [
            ("cl_abddqn", 298.026, 36.229, 5.543),
            ("cl_a2c", 287.175, 21.487, 3.952),
            ("ddpg", 279.439, 20.974, 5.063),
            ("crl", 294.148, 19.963, 4.754),
        ],
    ),
    (
        "case3",
        [
            ("cl_abddqn", 155.035, 20.901, 2.332),
            ("cl_a2c", -100.699, 35.154, 7.258),
            ("ddpg", 148.615, 9.002, 2.710),
            ("crl", 145.015, 28.618, 2.143),
        ],
    ),
];

/// Table 5: per case, CRL w/o CL's (AR, AFC, ASS); CRL's rows are those of Tables 2–4.
pub const ABLATION_WO_CL: [(&str, f64, f64, f64); 3] = [
    ("case1", 139.629, 21.893, 1.069),
    ("case2", -708.765, 48.951, 3.274),
    ("case3", 149.950, 19.557, 5.901),
];

/// The methods of the paper's Tables 2–4, among which "best" is judged.
const PAPER_METHODS: [&str; 4] = ["crl", "cl_abddqn", "cl_a2c", "ddpg"];
#[derive(Debug, Clone, Copy, PartialEq)]
enum Claim {
    /// `who` has the best `metric` of `among` (`higher`: larger is better; a "worst" claim is
    /// a best one with `higher` turned round).
    Best {
        metric: &'static str,
        who: &'static str,
        higher: bool,
    },
    /// `who` are the two best by `metric`, in either order.
    BestTwo {
        metric: &'static str,
        who: [&'static str; 2],
        higher: bool,
    },
    /// `a` does better than `b` on `metric`.
    Beats {
        metric: &'static str,
        a: &'static str,
        b: &'static str,
        higher: bool,
    },
    /// `who` fails the voyage (`false`: completes it).
    Fails { who: &'static str, fails: bool },
    /// As `Beats`, on a measure the paper shows as a figure, not a table: its text says `a`
    /// does better.
    FigureBeats {
        metric: &'static str,
        a: &'static str,
        b: &'static str,
        figure: &'static str,
    },
}

struct Finding {
    id: &'static str,
    /// `fuel`, `case1`, `case2` or `case3`: the metrics.json table the claim reads.
    table: &'static str,
    text: &'static str,
    claim: Claim,
}

const fn f(id: &'static str, table: &'static str, text: &'static str, claim: Claim) -> Finding {
    Finding {
        id,
        table,
        text,
        claim,
    }
}

use Claim::*;

/// The findings the paper's text states (sections 4.1–4.5), in its order.
const FINDINGS: [Finding; 23] = [
    f(
        "fuel.gbdt_best",
        "fuel",
        "GBDT (XGBoost) has the highest R²",
        Best {
            metric: "r2",
            who: "gbdt",
            higher: true,
        },
    ),
    f(
        "fuel.gbdt_rf_best_two",
        "fuel",
        "GBDT and RF are the two most accurate (R²)",
        BestTwo {
            metric: "r2",
            who: ["gbdt", "rf"],
            higher: true,
        },
    ),
    f(
        "fuel.svr_worst",
        "fuel",
        "SVR is the least accurate (R²)",
        Best {
            metric: "r2",
            who: "svr",
            higher: false,
        },
    ),
    f(
        "case1.crl_safest",
        "case1",
        "CRL has the lowest ASS",
        Best {
            metric: "ass",
            who: "crl",
            higher: false,
        },
    ),
    f(
        "case1.crl_less_fuel_than_cl_abddqn",
        "case1",
        "CRL burns less fuel than CL-ABDDQN",
        Beats {
            metric: "afc",
            a: "crl",
            b: "cl_abddqn",
            higher: false,
        },
    ),
    f(
        "case1.crl_less_fuel_than_ddpg",
        "case1",
        "CRL burns less fuel than DDPG",
        Beats {
            metric: "afc",
            a: "crl",
            b: "ddpg",
            higher: false,
        },
    ),
    f(
        "case1.ddpg_lower_ar_than_crl",
        "case1",
        "DDPG earns less reward than CRL",
        Beats {
            metric: "ar",
            a: "crl",
            b: "ddpg",
            higher: true,
        },
    ),
    f(
        "case1.cl_a2c_fails",
        "case1",
        "CL-A2C fails the voyage",
        Fails {
            who: "cl_a2c",
            fails: true,
        },
    ),
    f(
        "case2.crl_least_fuel",
        "case2",
        "CRL has the lowest AFC",
        Best {
            metric: "afc",
            who: "crl",
            higher: false,
        },
    ),
    f(
        "case2.cl_abddqn_best_ar",
        "case2",
        "CL-ABDDQN has the highest AR",
        Best {
            metric: "ar",
            who: "cl_abddqn",
            higher: true,
        },
    ),
    f(
        "case2.cl_a2c_safest",
        "case2",
        "CL-A2C has the lowest ASS",
        Best {
            metric: "ass",
            who: "cl_a2c",
            higher: false,
        },
    ),
    f(
        "case3.crl_safest",
        "case3",
        "CRL has the lowest ASS",
        Best {
            metric: "ass",
            who: "crl",
            higher: false,
        },
    ),
    f(
        "case3.ddpg_least_fuel",
        "case3",
        "DDPG has the lowest AFC",
        Best {
            metric: "afc",
            who: "ddpg",
            higher: false,
        },
    ),
    f(
        "case3.cl_abddqn_best_ar",
        "case3",
        "CL-ABDDQN has the highest AR",
        Best {
            metric: "ar",
            who: "cl_abddqn",
            higher: true,
        },
    ),
    f(
        "case3.cl_a2c_fails",
        "case3",
        "CL-A2C fails the voyage",
        Fails {
            who: "cl_a2c",
            fails: true,
        },
    ),
    f(
        "ablation.case1.crl_beats_wo_cl_ar",
        "case1",
        "Case 1: CRL earns more reward than CRL w/o CL",
        Beats {
            metric: "ar",
            a: "crl",
            b: "crl_wo_cl",
            higher: true,
        },
    ),
    f(
        "ablation.case1.crl_safer_than_wo_cl",
        "case1",
        "Case 1: CRL has a lower ASS than CRL w/o CL",
        Beats {
            metric: "ass",
            a: "crl",
            b: "crl_wo_cl",
            higher: false,
        },
    ),
    f(
        "ablation.case2.wo_cl_fails",
        "case2",
        "Case 2: CRL w/o CL fails the voyage",
        Fails {
            who: "crl_wo_cl",
            fails: true,
        },
    ),
    f(
        "ablation.case2.crl_completes",
        "case2",
        "Case 2: CRL completes the voyage",
        Fails {
            who: "crl",
            fails: false,
        },
    ),
    f(
        "ablation.case3.crl_safer_than_wo_cl",
        "case3",
        "Case 3: CRL has a lower ASS than CRL w/o CL",
        Beats {
            metric: "ass",
            a: "crl",
            b: "crl_wo_cl",
            higher: false,
        },
    ),
    f(
        "training.case1.crl_learns_faster",
        "case1",
        "Case 1: CRL's training reward rises faster than CRL w/o CL's (first quarter of training)",
        FigureBeats {
            metric: "training_early",
            a: "crl",
            b: "crl_wo_cl",
            figure: "its training-reward figure: CRL rises faster and steadier than CRL w/o CL",
        },
    ),
    f(
        "training.case2.crl_learns_faster",
        "case2",
        "Case 2: CRL's training reward rises faster than CRL w/o CL's (first quarter of training)",
        FigureBeats {
            metric: "training_early",
            a: "crl",
            b: "crl_wo_cl",
            figure: "its training-reward figure: CRL rises faster and steadier than CRL w/o CL",
        },
    ),
    f(
        "training.case3.crl_learns_faster",
        "case3",
        "Case 3: CRL's training reward rises faster than CRL w/o CL's (first quarter of training)",
        FigureBeats {
            metric: "training_early",
            a: "crl",
            b: "crl_wo_cl",
            figure: "its training-reward figure: CRL rises faster and steadier than CRL w/o CL",
        },
    ),
];

/// One value with its spread: (mean, standard error); the standard error is `None` where
/// there is one value or no sd.
pub(crate) type Val = (f64, Option<f64>);

/// The paper's value of `metric` for `who` in `table`.
fn paper_value(table: &str, who: &str, metric: &str) -> Option<f64> {
    if table == "fuel" {
        let r = TABLE1.iter().find(|r| r.0 == who)?;
        return match metric {
            "mae" => Some(r.1),
            "rmse" => Some(r.2),
            "r2" => Some(r.3),
            _ => None,
        };
    }
    let pick = |ar: f64, afc: f64, ass: f64| match metric {
        "ar" => Some(ar),
        "afc" => Some(afc),
        "ass" => Some(ass),
        _ => None,
    };
    if who == "crl_wo_cl" {
        let r = ABLATION_WO_CL.iter().find(|r| r.0 == table)?;
        return pick(r.1, r.2, r.3);
    }
    let (_, rows) = CASES.iter().find(|c| c.0 == table)?;
    let r = rows.iter().find(|r| r.0 == who)?;
    pick(r.1, r.2, r.3)
}

/// This run's value of `metric` for `who` in `table` of metrics.json.
pub(crate) fn run_value(m: &Value, table: &str, who: &str, metric: &str) -> Option<Val> {
    let v = &m[table][who][metric];
    // A case table's `{"mean", "sd", "n"}`, or Table 1's mean over `n` splits with its sd
    // beside it as `METRIC_std`.
    let (mean, sd, n) = match v.as_f64() {
        Some(x) => {
            let row = &m[table][who];
            (x, row[format!("{metric}_std")].as_f64(), row["n"].as_u64())
        }
        None => (v["mean"].as_f64()?, v["sd"].as_f64(), v["n"].as_u64()),
    };
    let se = match (sd, n) {
        (Some(sd), Some(n)) if n > 1 => Some(sd / (n as f64).sqrt()),
        _ => None,
    };
    Some((mean, se))
}

/// The candidates a "best" claim ranks: every fuel model, or the paper's four methods.
fn among(table: &str) -> Vec<&'static str> {
    if table == "fuel" {
        seaway_fuel::models::ModelKind::ALL
            .iter()
            .map(|k| k.name())
            .collect()
    } else {
        PAPER_METHODS.to_vec()
    }
}

/// Four significant digits (R² differences of the paper's Table 1 sit in the fourth).
fn fmt(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

fn fmt_val(v: Val) -> String {
    match v.1 {
        Some(se) => format!("{} (se {})", fmt(v.0), fmt(se)),
        None => fmt(v.0),
    }
}

/// Whether the gap between two values exceeds their combined standard error (`None` without
/// standard errors).
fn clear(a: Val, b: Val) -> Option<bool> {
    match (a.1, b.1) {
        (Some(x), Some(y)) => Some((a.0 - b.0).abs() > (x * x + y * y).sqrt()),
        _ => None,
    }
}

/// Ranks `who` of `table` by `metric`, best first, with values from `get`.
fn ranked<T: Copy>(
    table: &str,
    metric: &str,
    higher: bool,
    get: &dyn Fn(&str, &str, &str) -> Option<T>,
    key: fn(T) -> f64,
) -> Vec<(&'static str, T)> {
    let mut v: Vec<(&'static str, T)> = among(table)
        .into_iter()
        .filter_map(|w| get(table, w, metric).map(|x| (w, x)))
        .collect();
    v.sort_by(|a, b| {
        let o = key(a.1).total_cmp(&key(b.1));
        if higher {
            o.reverse()
        } else {
            o
        }
    });
    v
}

/// What a claim says of a set of values: (holds, text of the values, clear).
fn judge<T: Copy>(
    table: &str,
    claim: Claim,
    get: &dyn Fn(&str, &str, &str) -> Option<T>,
    key: fn(T) -> f64,
    show: fn(T) -> String,
    gap: fn(T, T) -> Option<bool>,
) -> Option<(bool, String, Option<bool>)> {
    match claim {
        Best {
            metric,
            who,
            higher,
        } => {
            let r = ranked(table, metric, higher, get, key);
            if r.len() < 2 || !r.iter().any(|x| x.0 == who) {
                return None;
            }
            let holds = r[0].0 == who;
            let (other, o) = if holds { r[1] } else { r[0] };
            let mine = r.iter().find(|x| x.0 == who)?.1;
            let text = if holds {
                format!("{who} {}; next {other} {}", show(mine), show(o))
            } else {
                format!("{other} {}; {who} {}", show(o), show(mine))
            };
            Some((holds, text, gap(mine, o)))
        }
        BestTwo {
            metric,
            who,
            higher,
        } => {
            let r = ranked(table, metric, higher, get, key);
            if r.len() < 3 || who.iter().any(|w| !r.iter().any(|x| x.0 == *w)) {
                return None;
            }
            let top: Vec<&str> = r[..2].iter().map(|x| x.0).collect();
            let holds = who.iter().all(|w| top.contains(w));
            let text = r[..3]
                .iter()
                .map(|(w, x)| format!("{w} {}", show(*x)))
                .collect::<Vec<_>>()
                .join(", ");
            Some((holds, text, gap(r[1].1, r[2].1)))
        }
        Beats {
            metric,
            a,
            b,
            higher,
        } => {
            let (x, y) = (get(table, a, metric)?, get(table, b, metric)?);
            let holds = if higher {
                key(x) > key(y)
            } else {
                key(x) < key(y)
            };
            Some((
                holds,
                format!("{a} {}, {b} {}", show(x), show(y)),
                gap(x, y),
            ))
        }
        Fails { .. } | FigureBeats { .. } => None,
    }
}

/// Every finding judged on `metrics` (a run's metrics.json): the `paper` key of metrics.json.
/// Each row: `id`, `finding`, `paper` (the paper's values), `here` (this run's), `agrees`
/// (null where the run lacks what the finding needs) and `clear` (the decisive gap exceeds
/// its standard error; null without one).
pub fn findings(metrics: &Value) -> Value {
    let mut rows = Vec::new();
    for fnd in &FINDINGS {
        let (paper, here) = match fnd.claim {
            Fails { who, fails } => {
                let p = paper_value(fnd.table, who, "ar").map(|ar| {
                    (
                        (ar < 0.0) == fails,
                        format!("{who} AR {}", fmt(ar)),
                        None::<bool>,
                    )
                });
                let h = run_value(metrics, fnd.table, who, "arrival_rate").map(|(rate, _)| {
                    (
                        (rate < 0.5) == fails,
                        format!("{who} arrives in {:.0} % of episodes", rate * 100.0),
                        None,
                    )
                });
                (p, h)
            }
            FigureBeats {
                metric,
                a,
                b,
                figure,
            } => (
                Some((true, figure.to_string(), None)),
                judge(
                    fnd.table,
                    Beats {
                        metric,
                        a,
                        b,
                        higher: true,
                    },
                    &|t, w, m| run_value(metrics, t, w, m),
                    |v| v.0,
                    fmt_val,
                    clear,
                ),
            ),
            c => (
                judge(fnd.table, c, &paper_value, |x| x, fmt, |_, _| None),
                judge(
                    fnd.table,
                    c,
                    &|t, w, m| run_value(metrics, t, w, m),
                    |v| v.0,
                    fmt_val,
                    clear,
                ),
            ),
        };
        let (paper_holds, paper_text) = paper
            .map(|p| (Some(p.0), p.1))
            .unwrap_or((None, "–".into()));
        let (agrees, here_text, clear) = match here {
            Some((h, t, c)) => (paper_holds.map(|p| p == h), t, c),
            None => (None, "not run".into(), None),
        };
        rows.push(json!({
            "id": fnd.id,
            "finding": fnd.text,
            "paper": paper_text,
            "here": here_text,
            "agrees": agrees,
            "clear": clear,
        }));
    }
    let judged = rows.iter().filter(|r| r["agrees"].is_boolean()).count();
    let agree = rows.iter().filter(|r| r["agrees"] == true).count();
    json!({"findings": rows, "judged": judged, "agree": agree})
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stat(mean: f64, sd: f64, n: u64) -> Value {
        json!({"mean": mean, "sd": sd, "n": n})
    }

    fn row(ar: f64, afc: f64, ass: f64, arrival: f64) -> Value {
        json!({"ar": stat(ar, 1.0, 10), "afc": stat(afc, 1.0, 10), "ass": stat(ass, 0.1, 10),
               "arrival_rate": stat(arrival, 0.0, 10)})
    }

    fn get<'a>(v: &'a Value, id: &str) -> &'a Value {
        v["findings"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["id"] == id)
            .unwrap()
    }

    #[test]
    fn the_papers_own_tables_agree_with_its_findings() {
        // metrics.json built from the paper's tables: every finding should hold on them.
        let mut m = serde_json::Map::new();
        let mut fuel = serde_json::Map::new();
        for (n, mae, rmse, r2) in TABLE1 {
            fuel.insert(n.into(), json!({"mae": mae, "rmse": rmse, "r2": r2}));
        }
        m.insert("fuel".into(), Value::Object(fuel));
        for (case, rows) in CASES {
            let mut c = serde_json::Map::new();
            for (w, ar, afc, ass) in rows {
                c.insert(
                    w.into(),
                    row(ar, afc, ass, if ar < 0.0 { 0.0 } else { 1.0 }),
                );
            }
            let wo = ABLATION_WO_CL.iter().find(|r| r.0 == case).unwrap();
            c.insert(
                "crl_wo_cl".into(),
                row(wo.1, wo.2, wo.3, if wo.1 < 0.0 { 0.0 } else { 1.0 }),
            );
            // The training-reward figure: CRL above CRL w/o CL early in training.
            c["crl"]["training_early"] = stat(-50.0, 20.0, 3);
            c["crl_wo_cl"]["training_early"] = stat(-400.0, 100.0, 3);
            m.insert(case.into(), Value::Object(c));
        }
        let v = findings(&Value::Object(m));
        assert_eq!(v["judged"], FINDINGS.len());
        for r in v["findings"].as_array().unwrap() {
            assert_eq!(r["agrees"], true, "{r}");
        }
        // CRL's ASS in case 1 (0.888) against CL-ABDDQN's (1.466), standard errors 0.1/√10.
        assert_eq!(get(&v, "case1.crl_safest")["clear"], true);
    }

    #[test]
    fn disagreement_and_missing_methods_are_reported() {
        let m = json!({
            "fuel": {"gbdt": {"r2": 0.97}, "rf": {"r2": 0.98}, "lgbm": {"r2": 0.975},
                     "svr": {"r2": 0.85}},
            "case1": {"crl": row(10.0, 20.0, 1.0, 1.0), "cl_abddqn": row(12.0, 19.0, 1.04, 1.0),
                      "cl_a2c": row(5.0, 30.0, 2.0, 0.8)},
        });
        let v = findings(&m);
        let best = get(&v, "fuel.gbdt_best");
        assert_eq!(best["agrees"], false);
        assert_eq!(best["here"], "rf 0.9800; gbdt 0.9700");
        assert!(best["clear"].is_null(), "these fuel rows carry no spread");
        // With the sd over three splits, the gap (0.01) is set against its standard error.
        let spread = json!({"fuel": {"gbdt": {"r2": 0.97, "r2_std": 0.001, "n": 3},
                                      "rf": {"r2": 0.98, "r2_std": 0.001, "n": 3}}});
        let b = findings(&spread);
        assert_eq!(get(&b, "fuel.gbdt_best")["clear"], true);
        assert_eq!(
            get(&b, "fuel.gbdt_best")["here"],
            "rf 0.9800 (se 0.0005774); gbdt 0.9700 (se 0.0005774)"
        );
        assert_eq!(get(&v, "fuel.gbdt_rf_best_two")["agrees"], false);
        assert_eq!(get(&v, "fuel.svr_worst")["agrees"], true);
        // CRL's ASS 1.0 against 1.04: lowest, but within the standard error (0.045).
        let safest = get(&v, "case1.crl_safest");
        assert_eq!(safest["agrees"], true);
        assert_eq!(safest["clear"], false);
        assert_eq!(
            get(&v, "case1.crl_less_fuel_than_cl_abddqn")["agrees"],
            false
        );
        // CL-A2C arrives in 80 %: it does not fail, as the paper says it does.
        let fails = get(&v, "case1.cl_a2c_fails");
        assert_eq!(fails["agrees"], false);
        assert_eq!(fails["here"], "cl_a2c arrives in 80 % of episodes");
        // No DDPG, no case 2 or 3 here.
        assert!(get(&v, "case1.crl_less_fuel_than_ddpg")["agrees"].is_null());
        assert_eq!(get(&v, "case2.crl_least_fuel")["here"], "not run");
        assert_eq!(v["judged"], 6);
    }
}
