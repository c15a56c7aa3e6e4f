//! Vessel static data, ship classes and resampled track points: the currency between AIS
//! import, synthetic traffic, the diffusion model and the environment.

use crate::time::UnixMs;
use serde::{Deserialize, Serialize};

/// Coarse ship classes, from the AIS ship-and-cargo type (ITU-R M.1371 table 53) or a text label.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShipClass {
    Cargo,
    Tanker,
    Passenger,
    Fishing,
    Tug,
    Pleasure,
    HighSpeed,
    Service,
    Other,
    Unknown,
}

impl ShipClass {
    pub const ALL: [ShipClass; 10] = [
        ShipClass::Cargo,
        ShipClass::Tanker,
        ShipClass::Passenger,
        ShipClass::Fishing,
        ShipClass::Tug,
        ShipClass::Pleasure,
        ShipClass::HighSpeed,
        ShipClass::Service,
        ShipClass::Other,
        ShipClass::Unknown,
    ];

    /// From the AIS ship type code (0–99), plus the MarineCadastre 1001–1025 extension codes.
    pub fn from_ais_code(code: u32) -> ShipClass {
        match code {
            70..=79 | 1003 | 1004 | 1016 => ShipClass::Cargo,
            80..=89 | 1017 | 1024 => ShipClass::Tanker,
            60..=69 | 1012..=1015 => ShipClass::Passenger,
            30 | 1001 | 1002 => ShipClass::Fishing,
            31 | 32 | 52 | 1023 | 1025 => ShipClass::Tug,
            36 | 37 | 1019 => ShipClass::Pleasure,
            40..=49 | 1018 => ShipClass::HighSpeed,
            33..=35 | 50 | 51 | 53..=59 | 1005..=1011 | 1020..=1022 => ShipClass::Service,
            0 => ShipClass::Unknown,
            _ => ShipClass::Other,
        }
    }

    /// A representative AIS code for a class (for data that has only a label).
    pub fn ais_code(self) -> u32 {
        match self {
            ShipClass::Cargo => 70,
            ShipClass::Tanker => 80,
            ShipClass::Passenger => 60,
            ShipClass::Fishing => 30,
            ShipClass::Tug => 52,
            ShipClass::Pleasure => 37,
            ShipClass::HighSpeed => 40,
            ShipClass::Service => 50,
            ShipClass::Other => 90,
            ShipClass::Unknown => 0,
        }
    }

    /// From a text label such as the DMA export's `shiptype` column (`Cargo`, `Tanker`, `HSC`…).
    pub fn from_label(s: &str) -> ShipClass {
        let l = s.trim().to_ascii_lowercase();
        if let Ok(code) = l.parse::<u32>() {
            return ShipClass::from_ais_code(code);
        }
        match l.as_str() {
            "cargo" | "container" | "bulk" | "bulk carrier" | "general cargo"
            | "container ship" => ShipClass::Cargo,
            "tanker" | "oil tanker" | "chemical tanker" | "lng carrier" | "gas carrier" => {
                ShipClass::Tanker
            }
            "passenger" | "ro-pax" | "cruise" | "ferry" => ShipClass::Passenger,
            "fishing" => ShipClass::Fishing,
            "tug" | "towing" | "towing long/wide" | "pushing" => ShipClass::Tug,
            "pleasure" | "sailing" | "yacht" => ShipClass::Pleasure,
            "hsc" | "high speed craft" | "wig" => ShipClass::HighSpeed,
            "sar" | "pilot" | "port tender" | "dredging" | "military" | "law enforcement"
            | "medical" | "diving" | "anti-pollution" | "spare 1" | "spare 2" => ShipClass::Service,
            "" | "undefined" | "unknown" | "not available" => ShipClass::Unknown,
            _ => ShipClass::Other,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ShipClass::Cargo => "cargo",
            ShipClass::Tanker => "tanker",
            ShipClass::Passenger => "passenger",
            ShipClass::Fishing => "fishing",
            ShipClass::Tug => "tug",
            ShipClass::Pleasure => "pleasure",
            ShipClass::HighSpeed => "high_speed",
            ShipClass::Service => "service",
            ShipClass::Other => "other",
            ShipClass::Unknown => "unknown",
        }
    }

    pub fn from_name(s: &str) -> Option<ShipClass> {
        ShipClass::ALL.into_iter().find(|c| c.name() == s)
    }
}

/// What a vessel says about itself (AIS messages 5, 19, 24 or CSV columns).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct VesselStatic {
    pub name: Option<String>,
    /// AIS ship-and-cargo type code.
    pub ship_type: Option<u32>,
    pub length_m: Option<f64>,
    pub beam_m: Option<f64>,
    pub draught_m: Option<f64>,
    pub imo: Option<u32>,
    pub callsign: Option<String>,
}

impl VesselStatic {
    /// Fills every field this one lacks from `other` (later reports win where both have it).
    pub fn merge_from(&mut self, other: &VesselStatic) {
        fn take<T: Clone>(dst: &mut Option<T>, src: &Option<T>) {
            if src.is_some() {
                dst.clone_from(src);
            }
        }
        take(&mut self.name, &other.name);
        take(&mut self.ship_type, &other.ship_type);
        take(&mut self.length_m, &other.length_m);
        take(&mut self.beam_m, &other.beam_m);
        take(&mut self.draught_m, &other.draught_m);
        take(&mut self.imo, &other.imo);
        take(&mut self.callsign, &other.callsign);
    }

    pub fn ship_class(&self) -> ShipClass {
        self.ship_type
            .map(ShipClass::from_ais_code)
            .unwrap_or(ShipClass::Unknown)
    }
}

/// One resampled point of a track.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackPoint {
    pub time_ms: UnixMs,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub sog_kn: f64,
    /// Course over ground, compass degrees.
    pub cog_deg: f64,
    /// True heading, compass degrees, when the source reported one.
    pub heading_deg: Option<f64>,
}

/// A segment of one vessel's voyage at a fixed interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Track {
    pub track_id: u64,
    pub mmsi: u32,
    pub vessel: VesselStatic,
    pub points: Vec<TrackPoint>,
}

impl Track {
    pub fn start_ms(&self) -> Option<UnixMs> {
        self.points.first().map(|p| p.time_ms)
    }
    pub fn end_ms(&self) -> Option<UnixMs> {
        self.points.last().map(|p| p.time_ms)
    }
}
