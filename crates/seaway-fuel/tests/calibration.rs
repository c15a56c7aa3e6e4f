//! The generator against EU MRV: for every ship type, the generated fleet's median fuel per
//! hour at sea and per nautical mile fall within 25 % of MRV's, computed here afresh from
//! `data/fuel/eu_mrv_2018_per_ship.csv`.

use rand::SeedableRng;
use seaway_fuel::records::Mode;
use seaway_fuel::synth::{generate_vessel, FleetConfig};
use seaway_fuel::FuelShipType;
use std::path::PathBuf;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// (fuel t per hour at sea, fuel kg per nm) medians by MRV label, ships with > 100 h at sea.
fn mrv_medians() -> std::collections::HashMap<String, (f64, f64)> {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/fuel/eu_mrv_2018_per_ship.csv");
    let mut rdr =
        csv::Reader::from_path(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let h = rdr.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (ty, fuel, sea_h, per_nm) = (
        col("ship_type"),
        col("fuel_t"),
        col("time_at_sea_h"),
        col("fuel_kg_per_nm"),
    );
    let mut by: std::collections::HashMap<String, (Vec<f64>, Vec<f64>)> = Default::default();
    for r in rdr.records() {
        let r = r.unwrap();
        let num = |i: usize| r.get(i).and_then(|s| s.parse::<f64>().ok());
        if let (Some(f), Some(h), Some(n)) = (num(fuel), num(sea_h), num(per_nm)) {
            if h > 100.0 && f > 0.0 && n > 0.0 {
                let e = by.entry(r.get(ty).unwrap().to_string()).or_default();
                e.0.push(f / h);
                e.1.push(n);
            }
        }
    }
    by.into_iter()
        .map(|(k, (a, b))| (k, (median(a), median(b))))
        .collect()
}

#[test]
fn generated_medians_within_25_percent_of_mrv() {
    let mrv = mrv_medians();
    let cfg = FleetConfig {
        vessels: 0,
        days: 365.0,
        seed: 11,
        ..Default::default()
    };
    let mut report = Vec::new();
    let mut worst: f64 = 0.0;
    for (k, ty) in FuelShipType::ALL.into_iter().enumerate() {
        let mut per_h = Vec::new();
        let mut per_nm = Vec::new();
        for v in 0..12u32 {
            let mut rng = rand::rngs::StdRng::seed_from_u64(1000 * k as u64 + u64::from(v));
            let recs = generate_vessel(ty, v + 1, &cfg, &mut rng);
            let fuel: f64 = recs.iter().map(|r| r.fcr_mt_per_h).sum();
            let sea_h = recs.iter().filter(|r| r.mode != Some(Mode::Port)).count() as f64;
            let nm: f64 = recs.iter().map(|r| r.distance_nm).sum();
            per_h.push(fuel / sea_h);
            per_nm.push(fuel * 1000.0 / nm);
        }
        let (gh, gn) = (median(per_h), median(per_nm));
        let (mh, mn) = mrv[ty.figures().mrv_label];
        let (eh, en) = (gh / mh - 1.0, gn / mn - 1.0);
        worst = worst.max(eh.abs()).max(en.abs());
        report.push(format!(
            "{:<28} t/h {gh:6.3} vs MRV {mh:6.3} ({:+5.1} %)   kg/nm {gn:6.1} vs MRV {mn:6.1} ({:+5.1} %)",
            ty.figures().mrv_label,
            eh * 100.0,
            en * 100.0
        ));
    }
    println!("{}", report.join("\n"));
    assert!(
        worst <= 0.25,
        "a median is {:.1} % off MRV:\n{}",
        worst * 100.0,
        report.join("\n")
    );
}
