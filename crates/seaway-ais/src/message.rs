//! AIS message bodies (ITU-R M.1371-5) decoded from a [`BitBuf`].
//!
//! Values keep their scaled units and their "not available" sentinels exactly as transmitted
//! (lon 181, lat 91, SOG 102.3 kn, COG 360, heading 511), the way gpsd reports them; the
//! accessors [`PositionReport::position`] and friends turn sentinels into `None` for cleaning.

use crate::bits::BitBuf;
use seaway_core::track::VesselStatic;

/// Common to every message: type, repeat indicator, source MMSI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Header {
    pub msg_type: u8,
    pub repeat: u8,
    pub mmsi: u32,
}

/// Types 1, 2, 3 (class A), 18 (class B), 19 (class B extended), 27 (long range), 9 (SAR
/// aircraft): everything that carries a position and motion.
#[derive(Debug, Clone, PartialEq)]
pub struct PositionReport {
    pub header: Header,
    /// Navigational status (types 1–3, 27); 15 = not defined.
    pub status: Option<u8>,
    /// Raw rate of turn indicator (types 1–3), −128 = not available.
    pub turn: Option<i8>,
    pub speed_kn: f64,
    pub accuracy: bool,
    pub lon_deg: f64,
    pub lat_deg: f64,
    pub course_deg: f64,
    /// True heading in degrees, 511 = not available.
    pub heading_deg: Option<u16>,
    /// UTC second of the report (60 = not available).
    pub second: Option<u8>,
    pub maneuver: Option<u8>,
    pub raim: bool,
    pub radio: Option<u32>,
    /// Extra fields of the class B, long-range and SAR variants.
    pub extra: PositionExtra,
}

#[derive(Debug, Clone, PartialEq)]
pub enum PositionExtra {
    ClassA,
    ClassB {
        reserved: u8,
        regional: u8,
        cs: bool,
        display: bool,
        dsc: bool,
        band: bool,
        msg22: bool,
        assigned: bool,
    },
    ClassBExtended {
        reserved: u8,
        regional: u8,
        statics: StaticReport,
        epfd: u8,
        dte: bool,
        assigned: bool,
    },
    LongRange {
        gnss: bool,
    },
    Sar {
        alt_m: u16,
        regional: u8,
        dte: bool,
        assigned: bool,
    },
}

impl PositionReport {
    /// Position with the not-available sentinels and impossible values removed.
    pub fn position(&self) -> Option<(f64, f64)> {
        let ok = self.lat_deg.abs() <= 90.0 && self.lon_deg.abs() <= 180.0;
        ok.then_some((self.lat_deg, self.lon_deg))
    }

    /// Speed over ground in knots; `None` for "not available" (102.3, or 63 for type 27).
    pub fn sog_kn(&self) -> Option<f64> {
        let na = match self.extra {
            PositionExtra::LongRange { .. } => 63.0,
            PositionExtra::Sar { .. } => 1023.0,
            _ => 102.3,
        };
        (self.speed_kn < na - 1e-9).then_some(self.speed_kn)
    }

    /// Course over ground in compass degrees; `None` for 360 (not available) and above.
    pub fn cog_deg(&self) -> Option<f64> {
        let na = if matches!(self.extra, PositionExtra::LongRange { .. }) {
            511.0
        } else {
            360.0
        };
        (self.course_deg < 360.0 && self.course_deg < na).then_some(self.course_deg)
    }

    pub fn heading(&self) -> Option<f64> {
        self.heading_deg.filter(|h| *h < 360).map(f64::from)
    }

    /// Is this a vessel (not a SAR aircraft)?
    pub fn is_vessel(&self) -> bool {
        !matches!(self.extra, PositionExtra::Sar { .. })
    }
}

/// Types 4 (base station) and 11 (UTC/date response).
#[derive(Debug, Clone, PartialEq)]
pub struct BaseStation {
    pub header: Header,
    pub year: u16,
    pub month: u8,
    pub day: u8,
    pub hour: u8,
    pub minute: u8,
    pub second: u8,
    pub accuracy: bool,
    pub lon_deg: f64,
    pub lat_deg: f64,
    pub epfd: u8,
    pub raim: bool,
    pub radio: u32,
}

/// Static and voyage data: type 5, the static part of 19, and type 24 parts A and B.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StaticReport {
    pub ais_version: Option<u8>,
    pub imo: Option<u32>,
    pub callsign: Option<String>,
    pub shipname: Option<String>,
    pub shiptype: Option<u8>,
    pub to_bow: Option<u16>,
    pub to_stern: Option<u16>,
    pub to_port: Option<u8>,
    pub to_starboard: Option<u8>,
    pub epfd: Option<u8>,
    /// ETA as (month, day, hour, minute), type 5 only.
    pub eta: Option<(u8, u8, u8, u8)>,
    pub draught_m: Option<f64>,
    pub destination: Option<String>,
    pub dte: Option<bool>,
    /// Type 24 only: 0 = part A, 1 = part B.
    pub partno: Option<u8>,
    pub vendorid: Option<String>,
    pub model: Option<u8>,
    pub serial: Option<u32>,
    pub mothership_mmsi: Option<u32>,
}

impl StaticReport {
    /// The vessel's static data with AIS "not available" values (0 dimensions, type 0, empty
    /// names) left out. Length and beam come from the antenna offsets.
    pub fn vessel(&self) -> VesselStatic {
        let len = match (self.to_bow, self.to_stern) {
            (Some(a), Some(b)) if a + b > 0 && a < 511 && b < 511 => Some(f64::from(a + b)),
            _ => None,
        };
        let beam = match (self.to_port, self.to_starboard) {
            (Some(a), Some(b)) if a + b > 0 && a < 63 && b < 63 => Some(f64::from(a + b)),
            _ => None,
        };
        VesselStatic {
            name: self.shipname.clone().filter(|s| !s.is_empty()),
            ship_type: self.shiptype.filter(|t| *t > 0).map(u32::from),
            length_m: len,
            beam_m: beam,
            draught_m: self.draught_m.filter(|d| *d > 0.0),
            imo: self.imo.filter(|i| *i > 0),
            callsign: self.callsign.clone().filter(|s| !s.is_empty()),
        }
    }
}

/// Type 21: aid to navigation.
#[derive(Debug, Clone, PartialEq)]
pub struct AidToNavigation {
    pub header: Header,
    pub aid_type: u8,
    pub name: String,
    pub accuracy: bool,
    pub lon_deg: f64,
    pub lat_deg: f64,
    pub to_bow: u16,
    pub to_stern: u16,
    pub to_port: u8,
    pub to_starboard: u8,
    pub epfd: u8,
    pub second: u8,
    pub off_position: bool,
    pub regional: u8,
    pub raim: bool,
    pub virtual_aid: bool,
    pub assigned: bool,
}

/// One decoded message.
#[derive(Debug, Clone, PartialEq)]
pub enum AisMessage {
    Position(PositionReport),
    BaseStation(BaseStation),
    Static {
        header: Header,
        report: StaticReport,
    },
    AidToNavigation(AidToNavigation),
    /// A type seaway does not decode beyond its header (binary messages, safety text, …).
    Other {
        header: Header,
    },
}

impl AisMessage {
    pub fn header(&self) -> Header {
        match self {
            AisMessage::Position(p) => p.header,
            AisMessage::BaseStation(b) => b.header,
            AisMessage::Static { header, .. } => *header,
            AisMessage::AidToNavigation(a) => a.header,
            AisMessage::Other { header } => *header,
        }
    }
}

/// Why a payload did not decode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// Shorter than its message type needs.
    TooShort,
    /// Message type 0 or above 27.
    UnknownType,
}

fn lonlat(
    b: &BitBuf,
    lon_at: usize,
    lon_bits: usize,
    lat_at: usize,
    lat_bits: usize,
    div: f64,
) -> (f64, f64) {
    (
        b.i(lon_at, lon_bits) as f64 / div,
        b.i(lat_at, lat_bits) as f64 / div,
    )
}

fn text_opt(b: &BitBuf, at: usize, chars: usize) -> Option<String> {
    (b.len() >= at + 6).then(|| b.text(at, chars))
}

/// Minimum bits for each supported type; shorter payloads are rejected as truncated.
fn min_bits(t: u8) -> usize {
    match t {
        1..=3 => 149,
        4 | 11 => 168,
        5 => 420,
        9 => 168,
        18 => 168,
        19 => 312,
        21 => 272,
        24 => 160,
        27 => 96,
        _ => 38,
    }
}

/// Decodes one reassembled payload.
pub fn decode(b: &BitBuf) -> Result<AisMessage, DecodeError> {
    if b.len() < 38 {
        return Err(DecodeError::TooShort);
    }
    let msg_type = b.u(0, 6) as u8;
    if msg_type == 0 || msg_type > 27 {
        return Err(DecodeError::UnknownType);
    }
    if b.len() < min_bits(msg_type) {
        return Err(DecodeError::TooShort);
    }
    let header = Header {
        msg_type,
        repeat: b.u(6, 2) as u8,
        mmsi: b.u(8, 30) as u32,
    };
    Ok(match msg_type {
        1..=3 => class_a(b, header),
        4 | 11 => base_station(b, header),
        5 => static_voyage(b, header),
        9 => sar_aircraft(b, header),
        18 | 19 => class_b(b, header, msg_type),
        21 => aid_to_navigation(b, header),
        24 => class_b_static(b, header)?,
        27 => long_range(b, header),
        _ => AisMessage::Other { header },
    })
}

/// Types 1–3: a class A position report.
fn class_a(b: &BitBuf, header: Header) -> AisMessage {
    let (lon, lat) = lonlat(b, 61, 28, 89, 27, 600_000.0);
    AisMessage::Position(PositionReport {
        header,
        status: Some(b.u(38, 4) as u8),
        turn: Some(b.i(42, 8) as i8),
        speed_kn: b.u(50, 10) as f64 / 10.0,
        accuracy: b.bool(60),
        lon_deg: lon,
        lat_deg: lat,
        course_deg: b.u(116, 12) as f64 / 10.0,
        heading_deg: Some(b.u(128, 9) as u16),
        second: Some(b.u(137, 6) as u8),
        maneuver: Some(b.u(143, 2) as u8),
        raim: b.bool(148),
        radio: Some(b.u(149, 19) as u32),
        extra: PositionExtra::ClassA,
    })
}

/// Types 4 and 11: a base station report (UTC and date response).
fn base_station(b: &BitBuf, header: Header) -> AisMessage {
    let (lon, lat) = lonlat(b, 79, 28, 107, 27, 600_000.0);
    AisMessage::BaseStation(BaseStation {
        header,
        year: b.u(38, 14) as u16,
        month: b.u(52, 4) as u8,
        day: b.u(56, 5) as u8,
        hour: b.u(61, 5) as u8,
        minute: b.u(66, 6) as u8,
        second: b.u(72, 6) as u8,
        accuracy: b.bool(78),
        lon_deg: lon,
        lat_deg: lat,
        epfd: b.u(134, 4) as u8,
        raim: b.bool(148),
        radio: b.u(149, 19) as u32,
    })
}

/// Type 5: class A static and voyage data.
fn static_voyage(b: &BitBuf, header: Header) -> AisMessage {
    AisMessage::Static {
        header,
        report: StaticReport {
            ais_version: Some(b.u(38, 2) as u8),
            imo: Some(b.u(40, 30) as u32),
            callsign: Some(b.text(70, 7)),
            shipname: Some(b.text(112, 20)),
            shiptype: Some(b.u(232, 8) as u8),
            to_bow: Some(b.u(240, 9) as u16),
            to_stern: Some(b.u(249, 9) as u16),
            to_port: Some(b.u(258, 6) as u8),
            to_starboard: Some(b.u(264, 6) as u8),
            epfd: Some(b.u(270, 4) as u8),
            eta: Some((
                b.u(274, 4) as u8,
                b.u(278, 5) as u8,
                b.u(283, 5) as u8,
                b.u(288, 6) as u8,
            )),
            draught_m: Some(b.u(294, 8) as f64 / 10.0),
            destination: Some(b.text(302, 20)),
            dte: Some(b.bool(422)),
            ..Default::default()
        },
    }
}

/// Type 9: a search-and-rescue aircraft position report.
fn sar_aircraft(b: &BitBuf, header: Header) -> AisMessage {
    let (lon, lat) = lonlat(b, 61, 28, 89, 27, 600_000.0);
    AisMessage::Position(PositionReport {
        header,
        status: None,
        turn: None,
        speed_kn: b.u(50, 10) as f64,
        accuracy: b.bool(60),
        lon_deg: lon,
        lat_deg: lat,
        course_deg: b.u(116, 12) as f64 / 10.0,
        heading_deg: None,
        second: Some(b.u(128, 6) as u8),
        maneuver: None,
        raim: b.bool(147),
        radio: Some(b.u(148, 20) as u32),
        extra: PositionExtra::Sar {
            alt_m: b.u(38, 12) as u16,
            regional: b.u(134, 8) as u8,
            dte: b.bool(142),
            assigned: b.bool(146),
        },
    })
}

/// Types 18 and 19: a class B position report, standard or extended.
fn class_b(b: &BitBuf, header: Header, msg_type: u8) -> AisMessage {
    let (lon, lat) = lonlat(b, 57, 28, 85, 27, 600_000.0);
    let reserved = b.u(38, 8) as u8;
    let extra = if msg_type == 18 {
        PositionExtra::ClassB {
            reserved,
            regional: b.u(139, 2) as u8,
            cs: b.bool(141),
            display: b.bool(142),
            dsc: b.bool(143),
            band: b.bool(144),
            msg22: b.bool(145),
            assigned: b.bool(146),
        }
    } else {
        PositionExtra::ClassBExtended {
            reserved,
            regional: b.u(139, 4) as u8,
            statics: StaticReport {
                shipname: Some(b.text(143, 20)),
                shiptype: Some(b.u(263, 8) as u8),
                to_bow: Some(b.u(271, 9) as u16),
                to_stern: Some(b.u(280, 9) as u16),
                to_port: Some(b.u(289, 6) as u8),
                to_starboard: Some(b.u(295, 6) as u8),
                epfd: Some(b.u(301, 4) as u8),
                dte: Some(b.bool(306)),
                ..Default::default()
            },
            epfd: b.u(301, 4) as u8,
            dte: b.bool(306),
            assigned: b.bool(307),
        }
    };
    AisMessage::Position(PositionReport {
        header,
        status: None,
        turn: None,
        speed_kn: b.u(46, 10) as f64 / 10.0,
        accuracy: b.bool(56),
        lon_deg: lon,
        lat_deg: lat,
        course_deg: b.u(112, 12) as f64 / 10.0,
        heading_deg: Some(b.u(124, 9) as u16),
        second: Some(b.u(133, 6) as u8),
        maneuver: None,
        raim: if msg_type == 18 {
            b.bool(147)
        } else {
            b.bool(305)
        },
        radio: (msg_type == 18).then(|| b.u(148, 20) as u32),
        extra,
    })
}

/// Type 21: an aid-to-navigation report.
fn aid_to_navigation(b: &BitBuf, header: Header) -> AisMessage {
    let (lon, lat) = lonlat(b, 164, 28, 192, 27, 600_000.0);
    let mut name = b.text(43, 20);
    if name.len() == 20 && b.len() > 272 {
        let ext_chars = (b.len() - 272) / 6;
        name.push_str(&b.text(272, ext_chars.min(14)));
    }
    AisMessage::AidToNavigation(AidToNavigation {
        header,
        aid_type: b.u(38, 5) as u8,
        name,
        accuracy: b.bool(163),
        lon_deg: lon,
        lat_deg: lat,
        to_bow: b.u(219, 9) as u16,
        to_stern: b.u(228, 9) as u16,
        to_port: b.u(237, 6) as u8,
        to_starboard: b.u(243, 6) as u8,
        epfd: b.u(249, 4) as u8,
        second: b.u(253, 6) as u8,
        off_position: b.bool(259),
        regional: b.u(260, 8) as u8,
        raim: b.bool(268),
        virtual_aid: b.bool(269),
        assigned: b.bool(270),
    })
}

/// Type 24: class B static data, part A or B.
fn class_b_static(b: &BitBuf, header: Header) -> Result<AisMessage, DecodeError> {
    let partno = b.u(38, 2) as u8;
    let report = if partno == 0 {
        StaticReport {
            partno: Some(0),
            shipname: text_opt(b, 40, 20),
            ..Default::default()
        }
    } else {
        if b.len() < 162 {
            return Err(DecodeError::TooShort);
        }
        let auxiliary = header.mmsi / 10_000_000 == 98;
        let mut r = StaticReport {
            partno: Some(partno),
            shiptype: Some(b.u(40, 8) as u8),
            vendorid: Some(b.text(48, 7)),
            model: Some(b.u(66, 4) as u8),
            serial: Some(b.u(70, 20) as u32),
            callsign: Some(b.text(90, 7)),
            ..Default::default()
        };
        if auxiliary {
            r.mothership_mmsi = Some(b.u(132, 30) as u32);
        } else {
            r.to_bow = Some(b.u(132, 9) as u16);
            r.to_stern = Some(b.u(141, 9) as u16);
            r.to_port = Some(b.u(150, 6) as u8);
            r.to_starboard = Some(b.u(156, 6) as u8);
        }
        r
    };
    Ok(AisMessage::Static { header, report })
}

/// Type 27: a long-range broadcast position report.
fn long_range(b: &BitBuf, header: Header) -> AisMessage {
    let (lon, lat) = lonlat(b, 44, 18, 62, 17, 600.0);
    AisMessage::Position(PositionReport {
        header,
        status: Some(b.u(40, 4) as u8),
        turn: None,
        speed_kn: b.u(79, 6) as f64,
        accuracy: b.bool(38),
        lon_deg: lon,
        lat_deg: lat,
        course_deg: b.u(85, 9) as f64,
        heading_deg: None,
        second: None,
        maneuver: None,
        raim: b.bool(39),
        radio: None,
        extra: PositionExtra::LongRange { gnss: b.bool(94) },
    })
}
