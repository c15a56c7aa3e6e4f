//! The one feature encoder shared by every fuel model and by the environment.
//!
//! Paper mode (d = 86): 7 numeric features — travel distance over the interval (nm), latitude,
//! longitude, SOG (kn), LOA (m), beam (m), gross tonnage — then one-hot ship type (12), month
//! (12), day of month (31) and hour (24).
//!
//! Physics mode (d = 87): SOG is replaced by speed through water and the current along track,
//! so a ship riding a favourable current is not taken to burn more (docs/design/spec.md "Beyond the paper").

use crate::records::Record;
use crate::ship::FuelShipType;
use chrono::{Datelike, Timelike};
use seaway_core::time::UnixMs;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeatureMode {
    Paper,
    Physics,
}

impl FeatureMode {
    pub fn parse(s: &str) -> Option<FeatureMode> {
        match s {
            "paper" => Some(FeatureMode::Paper),
            "physics" => Some(FeatureMode::Physics),
            _ => None,
        }
    }
}

/// What a fuel model needs to know about one interval of one ship: a record, or the
/// environment's own ship at a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuelInput {
    pub time_ms: UnixMs,
    pub distance_nm: f64,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub sog_kn: f64,
    pub stw_kn: f64,
    pub current_along_kn: f64,
    pub loa_m: f64,
    pub beam_m: f64,
    pub gt: f64,
    pub ship_type: FuelShipType,
}

impl From<&Record> for FuelInput {
    fn from(r: &Record) -> Self {
        FuelInput {
            time_ms: r.time_ms,
            distance_nm: r.distance_nm,
            lat_deg: r.lat_deg,
            lon_deg: r.lon_deg,
            sog_kn: r.sog_kn,
            stw_kn: r.stw(),
            current_along_kn: r.current_along(),
            loa_m: r.loa_m,
            beam_m: r.beam_m,
            gt: r.gt,
            ship_type: r.ship_type,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FeatureEncoder {
    pub mode: FeatureMode,
}

const ONE_HOT: usize = 12 + 12 + 31 + 24;

impl FeatureEncoder {
    pub fn new(mode: FeatureMode) -> Self {
        Self { mode }
    }

    fn numeric(&self) -> usize {
        match self.mode {
            FeatureMode::Paper => 7,
            FeatureMode::Physics => 8,
        }
    }

    /// Number of features: 86 in paper mode, 87 in physics mode.
    pub fn dim(&self) -> usize {
        self.numeric() + ONE_HOT
    }

    pub fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = match self.mode {
            FeatureMode::Paper => [
                "distance_nm",
                "lat",
                "lon",
                "sog_kn",
                "loa_m",
                "beam_m",
                "gt",
            ]
            .map(String::from)
            .to_vec(),
            FeatureMode::Physics => [
                "distance_nm",
                "lat",
                "lon",
                "stw_kn",
                "current_along_kn",
                "loa_m",
                "beam_m",
                "gt",
            ]
            .map(String::from)
            .to_vec(),
        };
        v.extend(
            FuelShipType::ALL
                .iter()
                .map(|t| format!("type_{}", t.name())),
        );
        v.extend((1..=12).map(|m| format!("month_{m}")));
        v.extend((1..=31).map(|d| format!("day_{d}")));
        v.extend((0..24).map(|h| format!("hour_{h}")));
        v
    }

    /// Writes the features of `x` into `out` (length [`Self::dim`]); no allocation.
    pub fn encode_into(&self, x: &FuelInput, out: &mut [f32]) {
        debug_assert_eq!(out.len(), self.dim());
        out.fill(0.0);
        let num: [f64; 8] = match self.mode {
            FeatureMode::Paper => [
                x.distance_nm,
                x.lat_deg,
                x.lon_deg,
                x.sog_kn,
                x.loa_m,
                x.beam_m,
                x.gt,
                0.0,
            ],
            FeatureMode::Physics => [
                x.distance_nm,
                x.lat_deg,
                x.lon_deg,
                x.stw_kn,
                x.current_along_kn,
                x.loa_m,
                x.beam_m,
                x.gt,
            ],
        };
        let k = self.numeric();
        for i in 0..k {
            out[i] = num[i] as f32;
        }
        let (month, day, hour) = match chrono::DateTime::from_timestamp_millis(x.time_ms) {
            Some(d) => (d.month() as usize, d.day() as usize, d.hour() as usize),
            None => (1, 1, 0),
        };
        out[k + x.ship_type.index()] = 1.0;
        out[k + 12 + month - 1] = 1.0;
        out[k + 24 + day - 1] = 1.0;
        out[k + 55 + hour] = 1.0;
    }

    /// Row-major feature matrix of many records (rows in order).
    pub fn encode_records(&self, records: &[Record]) -> Vec<f32> {
        let d = self.dim();
        let mut m = vec![0.0f32; records.len() * d];
        use rayon::prelude::*;
        m.par_chunks_mut(d)
            .zip(records.par_iter())
            .for_each(|(row, r)| self.encode_into(&FuelInput::from(r), row));
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_mode_has_86_features_physics_87() {
        let p = FeatureEncoder::new(FeatureMode::Paper);
        assert_eq!(p.dim(), 86);
        assert_eq!(p.names().len(), 86);
        let q = FeatureEncoder::new(FeatureMode::Physics);
        assert_eq!(q.dim(), 87);
        let x = FuelInput {
            time_ms: seaway_core::time::parse_utc_ms("2024-02-08T13:00:00Z").unwrap(),
            distance_nm: 12.0,
            lat_deg: 5.5,
            lon_deg: 80.0,
            sog_kn: 12.0,
            stw_kn: 13.0,
            current_along_kn: -1.0,
            loa_m: 190.0,
            beam_m: 32.0,
            gt: 32_000.0,
            ship_type: FuelShipType::BulkCarrier,
        };
        let mut out = vec![9.0; 86];
        p.encode_into(&x, &mut out);
        let names = p.names();
        let hot: Vec<&str> = out
            .iter()
            .zip(&names)
            .filter(|(v, _)| **v == 1.0)
            .map(|(_, n)| n.as_str())
            .collect();
        assert_eq!(hot, ["type_bulk_carrier", "month_2", "day_8", "hour_13"]);
        assert_eq!(out[3], 12.0);
        assert_eq!(
            out.iter().sum::<f32>(),
            12.0 + 5.5 + 80.0 + 12.0 + 190.0 + 32.0 + 32_000.0 + 4.0
        );
        let mut o2 = vec![0.0; 87];
        q.encode_into(&x, &mut o2);
        assert_eq!((o2[3], o2[4]), (13.0, -1.0));
    }
}
