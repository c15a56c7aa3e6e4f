//! Realistic generated operational records for a fleet (docs/design/spec.md section 3).
//!
//! Each vessel sails great-circle legs between major ports, waits at anchor, and lies in port.
//! Every hour at sea its fuel rate follows from physics:
//!
//! - main engine: an admiralty (cubic) law on speed through water, scaled by displacement^(2/3)
//!   (taken as GT^(2/3)), times added resistance from hull fouling and waves, times the SFOC
//!   curve of the engine load (lowest near 75 % MCR);
//! - auxiliary engines: a hotel and cargo load by ship type, carried by a shaft generator on
//!   some ships above 45 % MCR; an oil-fired boiler below 35 % MCR;
//! - manoeuvring at half speed in the first and last two hours of a leg;
//! - sea state: significant wave height by month and latitude (the Indian Ocean's south-west
//!   monsoon June–September, its north-east monsoon December–February, winter storms north of
//!   35° N, the Southern Ocean's westerlies south of 35° S), wandering hour to hour;
//! - currents: a wandering along-track component, so SOG differs from STW;
//! - hull fouling: added resistance growing month by month until a cleaning;
//! - loading: tankers, bulk and gas carriers sail laden one way and in ballast back (at about
//!   half the laden displacement), liners carry a part load that changes leg by leg; power at a
//!   given speed goes with displacement^(2/3) (admiralty), and none of the paper's 86 features
//!   sees it, as in real noon reports without the draught;
//! - port and anchor hours burn auxiliary fuel only; the four fuels are split as operated
//!   (HFO with a scrubber or LSFO on the main engine, DO at sea and LSGO in port on the
//!   auxiliaries); readings carry measurement noise.
//!
//! Calibration: each type's fuel per hour at sea and per nautical mile match the medians of
//! the EU MRV 2018 reports ([`crate::ship::TYPES`]); a test holds the generated medians within
//! 25 % of MRV's, computed afresh from `data/fuel`.

use crate::records::{Mode, Record};
use crate::ship::{FuelShipType, TypeFigures, TYPES};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use seaway_core::geo::LatLon;
use seaway_core::time::{UnixMs, MS_PER_H};
use serde::{Deserialize, Serialize};

/// Major ports (lat, lon) between which legs run.
const PORTS: [(&str, f64, f64); 28] = [
    ("Colombo", 6.95, 79.84),
    ("Singapore", 1.26, 103.82),
    ("Port Klang", 3.0, 101.39),
    ("Chennai", 13.1, 80.3),
    ("Mumbai", 18.94, 72.84),
    ("Karachi", 24.84, 66.98),
    ("Jebel Ali", 25.01, 55.06),
    ("Jeddah", 21.48, 39.17),
    ("Port Said", 31.26, 32.3),
    ("Piraeus", 37.94, 23.63),
    ("Algeciras", 36.13, -5.44),
    ("Rotterdam", 51.95, 4.05),
    ("Hamburg", 53.54, 9.97),
    ("Durban", -29.87, 31.04),
    ("Lagos", 6.43, 3.4),
    ("Santos", -23.98, -46.3),
    ("Houston", 29.73, -95.27),
    ("New York", 40.67, -74.04),
    ("Los Angeles", 33.73, -118.26),
    ("Shanghai", 31.23, 121.5),
    ("Hong Kong", 22.3, 114.17),
    ("Busan", 35.1, 129.04),
    ("Tokyo", 35.62, 139.78),
    ("Sydney", -33.97, 151.22),
    ("Chittagong", 22.31, 91.8),
    ("Port Hedland", -20.31, 118.58),
    ("Richards Bay", -28.8, 32.08),
    ("Ras Tanura", 26.64, 50.16),
];

/// The shortest span a fleet can be generated for: one hourly record.
pub const MIN_DAYS: f64 = 1.0 / 24.0;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FleetConfig {
    pub vessels: usize,
    pub days: f64,
    pub seed: u64,
    /// First record time (UTC).
    pub start_ms: UnixMs,
}

impl Default for FleetConfig {
    fn default() -> Self {
        Self {
            vessels: 300,
            days: 730.0,
            seed: 0,
            start_ms: seaway_core::time::parse_utc_ms("2023-01-01T00:00:00Z").unwrap(),
        }
    }
}

/// Mean significant wave height (m) by month (1–12) and position.
pub fn mean_wave_height_m(month: u32, lat: f64, lon: f64) -> f64 {
    let mut hs: f64 = 1.4;
    let north_indian = (0.0..=25.0).contains(&lat) && (40.0..=100.0).contains(&lon);
    if north_indian {
        hs += match month {
            6..=9 => 1.6,      // south-west monsoon
            12 | 1 | 2 => 0.5, // north-east monsoon
            5 | 10 => 0.5,
            _ => 0.0,
        };
    }
    if lat > 35.0 && matches!(month, 11 | 12 | 1 | 2 | 3) {
        hs += 1.2;
    }
    if lat < -35.0 {
        hs += 1.6;
    } else if lat < -25.0 {
        hs += 0.6;
    }
    hs
}

/// Expected added resistance from waves and fouling over a fleet's life, used to centre the
/// calibration: the median ship in median conditions burns MRV's median.
const MEAN_ADDED: f64 = 0.03;
/// Share of time in port in the voyage model, and at anchor (counted as time at sea by MRV).
const PORT_DAYS: (f64, f64) = (1.0, 5.0);
const ANCHOR_P: f64 = 0.5;
/// Hours waiting at anchor when a ship waits.
const ANCHOR_H: (i64, i64) = (12, 96);

struct Vessel {
    id: u32,
    fig: &'static TypeFigures,
    gt: f64,
    loa: f64,
    beam: f64,
    v_ref: f64,
    scrubber: bool,
    /// A shaft generator supplies the electrical load when the main engine runs above 45 % MCR.
    shaft_generator: bool,
    fouling_rate: f64,
}

/// How a type's cargo changes from leg to leg.
#[derive(Clone, Copy)]
enum Trade {
    /// Laden one way, in ballast back (now and then laden again on a triangle trade).
    Tramp,
    /// A part load that changes leg by leg.
    Liner,
    /// Passengers and vehicles: little change.
    Passenger,
}

fn trade(ty: FuelShipType) -> Trade {
    use FuelShipType::*;
    match ty {
        BulkCarrier | OilTanker | ChemicalTanker | GasCarrier | LngCarrier => Trade::Tramp,
        ContainerShip | GeneralCargo | VehicleCarrier | RoRo | RefrigeratedCargo => Trade::Liner,
        RoPax | Passenger => Trade::Passenger,
    }
}

/// Displacement in ballast (no cargo) over displacement fully laden: lightship plus ballast
/// water. Modelling assumptions, not taken from a data set here: tankers and bulk carriers
/// about halve (their cargo is most of their laden weight); LNG is light cargo; ro-ro and
/// passenger cargo weighs little against the hull.
fn ballast_displacement_frac(ty: FuelShipType) -> f64 {
    use FuelShipType::*;
    match ty {
        BulkCarrier | OilTanker => 0.5,
        ChemicalTanker => 0.55,
        GasCarrier => 0.65,
        LngCarrier => 0.75,
        ContainerShip | GeneralCargo | RefrigeratedCargo => 0.6,
        VehicleCarrier | RoRo => 0.8,
        RoPax | Passenger => 0.9,
    }
}

/// Probability that a tramp ship laden on one leg sails laden on the next (a triangle trade).
const TRAMP_LADEN_AGAIN: f64 = 0.2;
/// Cargo fraction of a laden tramp leg, of a liner leg, and of a passenger ship's leg.
const TRAMP_LADEN: (f64, f64) = (0.85, 1.0);
const LINER_LOAD: (f64, f64) = (0.3, 1.0);
const PASSENGER_LOAD: (f64, f64) = (0.6, 1.0);

/// The cargo fraction of the next leg, given the last one.
fn next_load_frac(ty: FuelShipType, last: f64, rng: &mut StdRng) -> f64 {
    match trade(ty) {
        Trade::Tramp => {
            if last > 0.0 && !rng.random_bool(TRAMP_LADEN_AGAIN) {
                0.0
            } else {
                rng.random_range(TRAMP_LADEN.0..TRAMP_LADEN.1)
            }
        }
        Trade::Liner => rng.random_range(LINER_LOAD.0..LINER_LOAD.1),
        Trade::Passenger => rng.random_range(PASSENGER_LOAD.0..PASSENGER_LOAD.1),
    }
}

/// Power at a given speed relative to full load: (displacement / laden displacement)^(2/3).
fn displacement_power(ty: FuelShipType, load_frac: f64) -> f64 {
    let b = ballast_displacement_frac(ty);
    (b + (1.0 - b) * load_frac).powf(2.0 / 3.0)
}

/// The mean of [`displacement_power`] over a type's legs, so that the calibration stays on
/// MRV's medians (which mix laden and ballast legs): midpoint sums over the load ranges and,
/// for tramps, the laden and ballast shares of the two-state chain (laden 1 / (2 − p)).
fn mean_displacement_power(ty: FuelShipType) -> f64 {
    let mean_over = |(lo, hi): (f64, f64)| {
        const N: usize = 64;
        (0..N)
            .map(|i| displacement_power(ty, lo + (hi - lo) * (i as f64 + 0.5) / N as f64))
            .sum::<f64>()
            / N as f64
    };
    match trade(ty) {
        Trade::Tramp => {
            let laden = 1.0 / (2.0 - TRAMP_LADEN_AGAIN);
            laden * mean_over(TRAMP_LADEN) + (1.0 - laden) * displacement_power(ty, 0.0)
        }
        Trade::Liner => mean_over(LINER_LOAD),
        Trade::Passenger => mean_over(PASSENGER_LOAD),
    }
}

/// Tests' data: a small generated fleet, its paper-feature encoder and matrix, and its fuel rates.
#[cfg(test)]
pub(crate) fn encoded_fleet(
    vessels: usize,
    days: f64,
    seed: u64,
) -> (Vec<Record>, crate::FeatureEncoder, Vec<f32>, Vec<f64>) {
    let recs = generate_fleet(&FleetConfig {
        vessels,
        days,
        seed,
        ..FleetConfig::default()
    });
    let enc = crate::FeatureEncoder::new(crate::FeatureMode::Paper);
    let x = enc.encode_records(&recs);
    let y = recs.iter().map(|r| r.fcr_mt_per_h).collect();
    (recs, enc, x, y)
}

/// Generates the fleet's records, vessel by vessel in parallel; same config, same records.
pub fn generate_fleet(cfg: &FleetConfig) -> Vec<Record> {
    let total: f64 = TYPES.iter().map(|t| f64::from(t.mrv_ships)).sum();
    let per_vessel: Vec<Vec<Record>> = (0..cfg.vessels)
        .into_par_iter()
        .map(|i| {
            let mut rng = StdRng::seed_from_u64(
                cfg.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (i as u64 + 1),
            );
            // Ship types in the proportions of the MRV fleet.
            let mut u = rng.random_range(0.0..total);
            let mut ty = TYPES[0].ship_type;
            for t in &TYPES {
                if u < f64::from(t.mrv_ships) {
                    ty = t.ship_type;
                    break;
                }
                u -= f64::from(t.mrv_ships);
            }
            generate_vessel(ty, i as u32 + 1, cfg, &mut rng)
        })
        .collect();
    per_vessel.into_iter().flatten().collect()
}

/// One vessel's records for the configured window.
pub fn generate_vessel(
    ty: FuelShipType,
    id: u32,
    cfg: &FleetConfig,
    rng: &mut StdRng,
) -> Vec<Record> {
    let v = draw_vessel(ty, id, rng);
    let hours = (cfg.days * 24.0).round() as i64;
    let short_sea = matches!(ty, FuelShipType::RoPax | FuelShipType::Passenger);
    let mut port = rng.random_range(0..PORTS.len());
    let mut run = VesselRun {
        v: &v,
        ty,
        cfg,
        hours,
        out: Vec::with_capacity(hours as usize),
        h: 0,
        months_since_clean: rng.random_range(0.0..24.0),
        hs_noise: 0.0,
        current: 0.0,
        // The load on arrival at the first port: a tramp ship has as likely come in laden as not.
        load_frac: 0.0,
    };
    run.load_frac = next_load_frac(ty, f64::from(u8::from(rng.random_bool(0.5))), rng);
    let mean_disp_power = mean_displacement_power(ty);
    // Start part-way through a port stay, so fleets do not all sail at hour 0.
    let mut port_hours_left = rng.random_range(0.0..48.0) as i64;
    while run.h < hours {
        // In port (and perhaps waiting at anchor first).
        let (lat, lon) = (PORTS[port].1, PORTS[port].2);
        run.idle(port_hours_left, (lat, lon), Mode::Port, rng);
        if run.h >= hours {
            break;
        }
        let here = LatLon::new(lat, lon);
        let next = next_port(short_sea, port, rng);
        let dest = LatLon::new(PORTS[next].1, PORTS[next].2);
        let n01: Normal<f64> = Normal::new(0.0, 1.0).unwrap();
        let leg_speed = v.v_ref * (1.0 + 0.07 * n01.sample(rng));
        run.load_frac = next_load_frac(ty, run.load_frac, rng);
        let disp_power = displacement_power(ty, run.load_frac) / mean_disp_power;
        run.sail(here, dest, leg_speed, disp_power, rng);
        // Cleaning at dry dock every 1–2.5 years.
        if run.months_since_clean > rng.random_range(12.0..30.0) {
            run.months_since_clean = 0.5;
        }
        port = next;
        // Ferries and cruise ships keep schedules; cargo ships often wait for a berth.
        if !short_sea && rng.random_bool(ANCHOR_P) {
            let wait = rng.random_range(ANCHOR_H.0..ANCHOR_H.1);
            let anchorage = (dest.lat_deg - 0.05, dest.lon_deg + 0.05);
            run.idle(wait, anchorage, Mode::Anchor, rng);
        }
        let days = if short_sea {
            rng.random_range(0.2..0.8)
        } else {
            rng.random_range(PORT_DAYS.0..PORT_DAYS.1)
        };
        port_hours_left = (days * 24.0) as i64;
    }
    run.out
}

/// A vessel of type `ty`: its size, operating speed and fittings drawn around the type's figures.
fn draw_vessel(ty: FuelShipType, id: u32, rng: &mut StdRng) -> Vessel {
    let fig = ty.figures();
    let n01: Normal<f64> = Normal::new(0.0, 1.0).unwrap();
    let size = (0.45 * n01.sample(rng)).exp();
    let gt = (fig.gt * size).round().max(500.0);
    Vessel {
        id,
        fig,
        gt,
        loa: fig.loa_m * (gt / fig.gt).powf(1.0 / 3.0) * (1.0 + 0.03 * n01.sample(rng)),
        beam: fig.beam_m * (gt / fig.gt).powf(1.0 / 3.0) * (1.0 + 0.03 * n01.sample(rng)),
        // Operating speed: between MRV's average speed and the speed its medians imply (fuel per
        // hour over fuel per mile), so both calibration targets are met evenly.
        v_ref: (fig.mrv_speed_kn * fig.mrv_fuel_t_per_h_at_sea * 1000.0 / fig.mrv_fuel_kg_per_nm)
            .sqrt()
            * (0.08 * n01.sample(rng)).exp(),
        scrubber: rng.random_bool(0.3),
        shaft_generator: rng.random_bool(0.4),
        fouling_rate: rng.random_range(0.3..1.0),
    }
}

/// The port after `port`: ferries and cruise ships shuttle between near neighbours, others go
/// anywhere.
fn next_port(short_sea: bool, port: usize, rng: &mut StdRng) -> usize {
    let here = LatLon::new(PORTS[port].1, PORTS[port].2);
    if short_sea {
        let mut near: Vec<(f64, usize)> = (0..PORTS.len())
            .filter(|&j| j != port)
            .map(|j| (here.distance_nm(LatLon::new(PORTS[j].1, PORTS[j].2)), j))
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        near[rng.random_range(0..3)].1
    } else {
        loop {
            let j = rng.random_range(0..PORTS.len());
            if j != port {
                break j;
            }
        }
    }
}

/// One vessel's record-keeping over the span: the hour reached, its records, and the slowly
/// varying state (hull fouling, the weather's and the current's AR(1) noise, the load).
struct VesselRun<'a> {
    v: &'a Vessel,
    ty: FuelShipType,
    cfg: &'a FleetConfig,
    hours: i64,
    out: Vec<Record>,
    h: i64,
    months_since_clean: f64,
    hs_noise: f64,
    current: f64,
    load_frac: f64,
}

impl VesselRun<'_> {
    /// Up to `hours` hours in port or at anchor at `(lat, lon)`, ending at the span's end.
    fn idle(&mut self, hours: i64, (lat, lon): (f64, f64), mode: Mode, rng: &mut StdRng) {
        for _ in 0..hours.max(0) {
            if self.h >= self.hours {
                break;
            }
            self.out.push(idle_record(
                self.v,
                self.cfg,
                self.h,
                lat,
                lon,
                mode,
                self.months_since_clean,
                self.load_frac,
                rng,
            ));
            self.h += 1;
        }
    }

    /// The leg from `here` to `dest` at about `leg_speed` kn through water, an hourly sea
    /// record each, ending at the span's end.
    fn sail(
        &mut self,
        here: LatLon,
        dest: LatLon,
        leg_speed: f64,
        disp_power: f64,
        rng: &mut StdRng,
    ) {
        let (v, ty, cfg, hours) = (self.v, self.ty, self.cfg, self.hours);
        let n01: Normal<f64> = Normal::new(0.0, 1.0).unwrap();
        let leg_nm = here.distance_nm(dest);
        let mut done_nm = 0.0;
        let mut leg_hour = 0;
        while done_nm < leg_nm && self.h < hours {
            let pos = here.interpolate(dest, done_nm / leg_nm);
            let t = cfg.start_ms + self.h * MS_PER_H;
            let month = month_of(t);
            // Log wave height wanders: AR(1), stationary σ 0.3.
            self.hs_noise = 0.9 * self.hs_noise + 0.3 * (1.0f64 - 0.81).sqrt() * n01.sample(rng);
            let hs = (mean_wave_height_m(month, pos.lat_deg, pos.lon_deg) * self.hs_noise.exp())
                .clamp(0.2, 12.0);
            // Along-track current: AR(1), stationary σ 0.4 kn.
            self.current = 0.95 * self.current + 0.4 * (1.0f64 - 0.9025).sqrt() * n01.sample(rng);
            // Voluntary speed loss in heavy weather.
            let mut stw =
                (leg_speed + 0.15 * n01.sample(rng) - 0.35 * (hs - 3.0).max(0.0)).max(3.0);
            // Manoeuvring out of and into port: the first and last two hours at half speed.
            if leg_hour < 2 || leg_nm - done_nm < 2.0 * leg_speed {
                stw *= 0.5;
            }
            leg_hour += 1;
            let sog = (stw + self.current).max(0.5);
            let step_nm = sog.min(leg_nm - done_nm);
            let fouling = self.months_since_clean * v.fouling_rate / 100.0;
            let added = 0.015 * hs * hs + fouling;
            let fcr_true = sea_fcr(v, stw, added, disp_power);
            let aux = aux_fcr(v);
            let main = (fcr_true - aux).max(0.0);
            let noise = 1.0 + 0.05 * n01.sample(rng);
            let (hfo, lsfo) = if v.scrubber {
                (main * noise, 0.0)
            } else {
                (0.0, main * noise)
            };
            self.out.push(Record {
                vessel_id: v.id,
                time_ms: t,
                lat_deg: pos.lat_deg,
                lon_deg: pos.lon_deg,
                distance_nm: step_nm,
                sog_kn: sog + 0.1 * n01.sample(rng),
                stw_kn: Some(stw + 0.1 * n01.sample(rng)),
                current_kn: Some(self.current),
                loa_m: v.loa,
                beam_m: v.beam,
                gt: v.gt,
                ship_type: ty,
                mode: Some(Mode::Sea),
                wave_height_m: Some(hs),
                fouling_pct: Some(fouling * 100.0),
                load_frac: Some(self.load_frac),
                hfo_t: Some(hfo),
                lsfo_t: Some(lsfo),
                do_t: Some(aux * noise),
                lsgo_t: Some(0.0),
                fcr_mt_per_h: fcr_true * noise,
            });
            done_nm += step_nm;
            self.h += 1;
            self.months_since_clean += 1.0 / 730.0;
        }
    }
}

fn month_of(t: UnixMs) -> u32 {
    use chrono::Datelike;
    chrono::DateTime::from_timestamp_millis(t)
        .map(|d| d.month())
        .unwrap_or(1)
}

/// Fuel at sea before noise, t/h; `disp_power` is the loading's power factor relative to the
/// type's mean.
fn sea_fcr(v: &Vessel, stw: f64, added: f64, disp_power: f64) -> f64 {
    let fig = v.fig;
    let at_sea_ref = fig.mrv_fuel_t_per_h_at_sea * (1.0 - fig.mrv_berth_share);
    let scale = (v.gt / fig.gt).powf(2.0 / 3.0);
    let main_ref = at_sea_ref * (1.0 - fig.aux_share) * scale;
    // Engine load relative to MCR: the design speed is 25 % above the operating speed.
    let v_design = v.v_ref * 1.25;
    let load = ((stw / v_design).powi(3) * (1.0 + added) * disp_power).min(1.1);
    let load_ref = (1.0f64 / 1.25).powi(3) * (1.0 + MEAN_ADDED);
    let sfoc = |l: f64| 1.0 + 0.3 * (l - 0.75).powi(2);
    let main = main_ref * (stw / v.v_ref).powi(3) * (1.0 + added) / (1.0 + MEAN_ADDED)
        * disp_power
        * sfoc(load)
        / sfoc(load_ref);
    // Machinery regimes: with a shaft generator above 45 % MCR the main engine carries the
    // electrical load at its lower SFOC; below 35 % MCR the exhaust-gas boiler gives too little
    // steam and an oil-fired boiler burns (cargo heating makes tankers' larger).
    let aux = aux_fcr(v);
    let aux = if v.shaft_generator && load >= 0.45 {
        aux * (0.3 + 0.7 * 0.85)
    } else {
        aux
    };
    let boiler = if load < 0.35 { boiler_fcr(v) } else { 0.0 };
    main + aux + boiler
}

fn boiler_fcr(v: &Vessel) -> f64 {
    let per_h = match v.fig.ship_type {
        FuelShipType::OilTanker | FuelShipType::ChemicalTanker => 0.08,
        FuelShipType::Passenger | FuelShipType::RoPax => 0.06,
        _ => 0.03,
    };
    per_h * (v.gt / v.fig.gt).powf(0.7)
}

fn aux_fcr(v: &Vessel) -> f64 {
    let fig = v.fig;
    fig.mrv_fuel_t_per_h_at_sea
        * (1.0 - fig.mrv_berth_share)
        * fig.aux_share
        * (v.gt / fig.gt).powf(0.7)
}

/// Fuel in port so that the berth share of the fleet's fuel matches MRV: per port hour, the
/// berth fuel MRV reports per sea hour times the model's sea hours per port hour.
fn port_fcr(v: &Vessel) -> f64 {
    let fig = v.fig;
    let b = fig.mrv_berth_share;
    let mean_port_h = if matches!(fig.ship_type, FuelShipType::RoPax | FuelShipType::Passenger) {
        12.0
    } else {
        24.0 * (PORT_DAYS.0 + PORT_DAYS.1) / 2.0
    };
    // Sea hours per port stay: a mean leg plus anchorage.
    let mean_leg_h = if matches!(fig.ship_type, FuelShipType::RoPax | FuelShipType::Passenger) {
        30.0
    } else {
        5_400.0 / fig.mrv_speed_kn
    };
    let anchor_h = if mean_port_h < 24.0 {
        0.0
    } else {
        ANCHOR_P * (ANCHOR_H.0 + ANCHOR_H.1) as f64 / 2.0
    };
    let sea_per_port = (mean_leg_h + anchor_h) / mean_port_h;
    let at_sea_ref = fig.mrv_fuel_t_per_h_at_sea * (1.0 - b) * (v.gt / fig.gt).powf(2.0 / 3.0);
    at_sea_ref * b / (1.0 - b) * sea_per_port
}

#[allow(clippy::too_many_arguments)]
fn idle_record(
    v: &Vessel,
    cfg: &FleetConfig,
    h: i64,
    lat: f64,
    lon: f64,
    mode: Mode,
    months: f64,
    load_frac: f64,
    rng: &mut StdRng,
) -> Record {
    let n = 1.0 + 0.05 * Normal::new(0.0, 1.0).unwrap().sample(rng);
    let fcr = match mode {
        Mode::Port => port_fcr(v),
        _ => aux_fcr(v) * 1.1,
    } * n;
    let t = cfg.start_ms + h * MS_PER_H;
    Record {
        vessel_id: v.id,
        time_ms: t,
        lat_deg: lat,
        lon_deg: lon,
        distance_nm: 0.0,
        sog_kn: 0.0,
        stw_kn: Some(0.0),
        current_kn: Some(0.0),
        loa_m: v.loa,
        beam_m: v.beam,
        gt: v.gt,
        ship_type: v.fig.ship_type,
        mode: Some(mode),
        wave_height_m: Some(mean_wave_height_m(month_of(t), lat, lon)),
        fouling_pct: Some(months * v.fouling_rate),
        load_frac: Some(load_frac),
        hfo_t: Some(0.0),
        lsfo_t: Some(0.0),
        do_t: Some(if mode == Mode::Anchor { fcr } else { 0.0 }),
        lsgo_t: Some(if mode == Mode::Port { fcr } else { 0.0 }),
        fcr_mt_per_h: fcr,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Over many legs a tramp ship sails in ballast on 1 − 1/(2 − p) of them (p: laden again),
    /// a liner never does, and every type's loading power averages to 1 over its legs, so the
    /// MRV calibration is kept.
    #[test]
    fn loading_follows_the_trade_and_averages_to_one() {
        let mut rng = StdRng::seed_from_u64(7);
        for ty in FuelShipType::ALL {
            let (mut last, mut ballast, mut power) = (1.0, 0usize, 0.0);
            let legs = 40_000;
            for _ in 0..legs {
                last = next_load_frac(ty, last, &mut rng);
                ballast += usize::from(last == 0.0);
                power += displacement_power(ty, last) / mean_displacement_power(ty);
            }
            let share = ballast as f64 / legs as f64;
            let want = match trade(ty) {
                Trade::Tramp => 1.0 - 1.0 / (2.0 - TRAMP_LADEN_AGAIN),
                _ => 0.0,
            };
            assert!((share - want).abs() < 0.01, "{ty:?}: ballast on {share}");
            let mean = power / legs as f64;
            assert!(
                (mean - 1.0).abs() < 0.005,
                "{ty:?}: mean power factor {mean}"
            );
        }
        // In ballast a bulk carrier needs (0.5)^(2/3) of its laden power at the same speed.
        let ratio = displacement_power(FuelShipType::BulkCarrier, 0.0)
            / displacement_power(FuelShipType::BulkCarrier, 1.0);
        assert!((ratio - 0.5f64.powf(2.0 / 3.0)).abs() < 1e-12);
    }
}
