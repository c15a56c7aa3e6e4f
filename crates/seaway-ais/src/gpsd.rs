//! JSON lines in gpsd's vocabulary (`gpsdecode -j`): the same field names, units and printed
//! precision, so tools written against gpsd read seaway's output unchanged. Fields gpsd does
//! not print (`partno`, `rx_time`, `talker`) are extras.

use crate::message::{AisMessage, PositionExtra, PositionReport, StaticReport};
use crate::nmea::Decoded;
use seaway_core::time::format_utc;
use std::fmt::Write;

struct Obj<'a> {
    out: &'a mut String,
}

impl<'a> Obj<'a> {
    fn raw(&mut self, k: &str, v: std::fmt::Arguments) {
        let _ = write!(self.out, ",\"{k}\":{v}");
    }
    fn u(&mut self, k: &str, v: impl std::fmt::Display) {
        self.raw(k, format_args!("{v}"));
    }
    fn b(&mut self, k: &str, v: bool) {
        self.raw(k, format_args!("{v}"));
    }
    fn f(&mut self, k: &str, v: f64, decimals: usize) {
        self.raw(k, format_args!("{v:.decimals$}"));
    }
    fn s(&mut self, k: &str, v: &str) {
        let _ = write!(self.out, ",\"{k}\":");
        self.out.push('"');
        for c in v.chars() {
            match c {
                '"' => self.out.push_str("\\\""),
                '\\' => self.out.push_str("\\\\"),
                c if (c as u32) < 0x20 => {
                    let _ = write!(self.out, "\\u{:04x}", c as u32);
                }
                c => self.out.push(c),
            }
        }
        self.out.push('"');
    }
}

pub fn status_text(s: u8) -> &'static str {
    const T: [&str; 16] = [
        "Under way using engine",
        "At anchor",
        "Not under command",
        "Restricted maneuverability",
        "Constrained by her draught",
        "Moored",
        "Aground",
        "Engaged in fishing",
        "Under way sailing",
        "Reserved for HSC",
        "Reserved for WIG",
        "Reserved",
        "Reserved",
        "Reserved",
        "AIS-SART is active",
        "Not defined",
    ];
    T[usize::from(s & 15)]
}

pub fn epfd_text(e: u8) -> String {
    const T: [&str; 9] = [
        "Undefined",
        "GPS",
        "GLONASS",
        "Combined GPS/GLONASS",
        "Loran-C",
        "Chayka",
        "Integrated navigation system",
        "Surveyed",
        "Galileo",
    ];
    match e {
        0..=8 => T[usize::from(e)].to_string(),
        15 => "Internal GNSS".to_string(),
        _ => format!("Reserved ({e})"),
    }
}

/// ITU-R M.1371 table 53 in gpsd's wording.
pub fn shiptype_text(t: u8) -> String {
    let hazard = |base: &str, d: u8| -> String {
        match d {
            0 => format!("{base} - all ships of this type"),
            1..=4 => format!("{base} - Hazardous category {}", (b'A' + d - 1) as char),
            9 => format!("{base} - No additional information"),
            _ => format!("{base} - Reserved for future use"),
        }
    };
    match t {
        0 => "Not available".into(),
        1..=19 => "Reserved for future use".into(),
        20..=29 => hazard("Wing in ground (WIG)", t - 20),
        30 => "Fishing".into(),
        31 => "Towing".into(),
        32 => "Towing: length exceeds 200m or breadth exceeds 25m".into(),
        33 => "Dredging or underwater ops".into(),
        34 => "Diving ops".into(),
        35 => "Military ops".into(),
        36 => "Sailing".into(),
        37 => "Pleasure Craft".into(),
        38 | 39 => "Reserved".into(),
        40..=49 => hazard("High speed craft (HSC)", t - 40),
        50 => "Pilot Vessel".into(),
        51 => "Search and Rescue vessel".into(),
        52 => "Tug".into(),
        53 => "Port Tender".into(),
        54 => "Anti-pollution equipment".into(),
        55 => "Law Enforcement".into(),
        56 | 57 => "Spare - Local Vessel".into(),
        58 => "Medical Transport".into(),
        59 => "Ship according to RR Resolution No. 18".into(),
        60..=69 => hazard("Passenger", t - 60),
        70..=79 => hazard("Cargo", t - 70),
        80..=89 => hazard("Tanker", t - 80),
        90..=99 => hazard("Other Type", t - 90),
        _ => "Unknown".into(),
    }
}

fn turn_text(t: i8) -> String {
    match t {
        -128 => "n/a".into(),
        127 => "fastright".into(),
        -127 => "fastleft".into(),
        r => {
            let rot = f64::from(r) / 4.733;
            format!("{:.2}", rot * rot * rot.signum())
        }
    }
}

fn position(o: &mut Obj, p: &PositionReport) {
    let long_range = matches!(p.extra, PositionExtra::LongRange { .. });
    let sar = matches!(p.extra, PositionExtra::Sar { .. });
    if let Some(s) = p.status {
        o.u("status", s);
        o.s("status_text", status_text(s));
    }
    if let Some(t) = p.turn {
        o.s("turn", &turn_text(t));
    }
    match p.extra {
        PositionExtra::ClassB { reserved, .. } | PositionExtra::ClassBExtended { reserved, .. } => {
            o.u("reserved", reserved)
        }
        PositionExtra::Sar { alt_m, .. } => o.u("alt", alt_m),
        _ => {}
    }
    if long_range || sar {
        o.u("speed", p.speed_kn as u32);
    } else {
        o.f("speed", p.speed_kn, 1);
    }
    o.b("accuracy", p.accuracy);
    let d = if long_range { 4 } else { 7 };
    o.f("lon", p.lon_deg, d);
    o.f("lat", p.lat_deg, d);
    if long_range {
        o.u("course", p.course_deg as u32);
    } else {
        o.f("course", p.course_deg, 1);
    }
    if let Some(h) = p.heading_deg {
        o.u("heading", h);
    }
    if let Some(s) = p.second {
        o.u("second", s);
    }
    if let Some(m) = p.maneuver {
        o.u("maneuver", m);
    }
    o.b("raim", p.raim);
    if let Some(r) = p.radio {
        o.u("radio", r);
    }
    match &p.extra {
        PositionExtra::ClassA => {}
        PositionExtra::ClassB {
            regional,
            cs,
            display,
            dsc,
            band,
            msg22,
            assigned,
            ..
        } => {
            o.u("regional", regional);
            o.b("cs", *cs);
            o.b("display", *display);
            o.b("dsc", *dsc);
            o.b("band", *band);
            o.b("msg22", *msg22);
            o.b("assigned", *assigned);
        }
        PositionExtra::ClassBExtended {
            regional,
            statics,
            epfd,
            dte,
            assigned,
            ..
        } => {
            o.u("regional", regional);
            statics_fields(o, statics);
            o.u("epfd", epfd);
            o.s("epfd_text", &epfd_text(*epfd));
            o.u("dte", u8::from(*dte));
            o.b("assigned", *assigned);
        }
        PositionExtra::LongRange { gnss } => o.b("gnss", *gnss),
        PositionExtra::Sar {
            regional,
            dte,
            assigned,
            ..
        } => {
            o.u("regional", regional);
            o.u("dte", u8::from(*dte));
            o.b("assigned", *assigned);
        }
    }
}

fn statics_fields(o: &mut Obj, r: &StaticReport) {
    if let Some(p) = r.partno {
        o.u("partno", p);
    }
    if let Some(v) = r.ais_version {
        o.u("ais_version", v);
    }
    if let Some(v) = r.imo {
        o.u("imo", v);
    }
    if let Some(v) = &r.callsign {
        o.s("callsign", v);
    }
    if let Some(v) = &r.shipname {
        o.s("shipname", v);
    }
    if let Some(v) = r.shiptype {
        o.u("shiptype", v);
        o.s("shiptype_text", &shiptype_text(v));
    }
    if let Some(v) = &r.vendorid {
        o.s("vendorid", v);
    }
    if let Some(v) = r.model {
        o.u("model", v);
    }
    if let Some(v) = r.serial {
        o.u("serial", v);
    }
    if let Some(v) = r.mothership_mmsi {
        o.u("mothership_mmsi", v);
    }
    if let Some(v) = r.to_bow {
        o.u("to_bow", v);
    }
    if let Some(v) = r.to_stern {
        o.u("to_stern", v);
    }
    if let Some(v) = r.to_port {
        o.u("to_port", v);
    }
    if let Some(v) = r.to_starboard {
        o.u("to_starboard", v);
    }
}

/// Appends one decoded message as a gpsd-style JSON object and a newline to `out`.
pub fn write_json(out: &mut String, d: &Decoded) {
    let h = d.message.header();
    let _ = write!(
        out,
        "{{\"class\":\"AIS\",\"type\":{},\"repeat\":{},\"mmsi\":{},\"scaled\":true",
        h.msg_type, h.repeat, h.mmsi
    );
    let mut o = Obj { out };
    o.s("talker", std::str::from_utf8(&d.talker).unwrap_or("??"));
    if let Some(t) = d.time_ms {
        o.s("rx_time", &format_utc(t));
    }
    match &d.message {
        AisMessage::Position(p) => position(&mut o, p),
        AisMessage::BaseStation(b) => {
            o.s(
                "timestamp",
                &format!(
                    "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}Z",
                    b.year, b.month, b.day, b.hour, b.minute, b.second
                ),
            );
            o.b("accuracy", b.accuracy);
            o.f("lon", b.lon_deg, 7);
            o.f("lat", b.lat_deg, 7);
            o.u("epfd", b.epfd);
            o.s("epfd_text", &epfd_text(b.epfd));
            o.b("raim", b.raim);
            o.u("radio", b.radio);
        }
        AisMessage::Static { report, .. } => {
            statics_fields(&mut o, report);
            if let Some(e) = report.epfd {
                o.u("epfd", e);
                o.s("epfd_text", &epfd_text(e));
            }
            if let Some((mo, da, ho, mi)) = report.eta {
                o.s("eta", &format!("{mo:02}-{da:02}T{ho:02}:{mi:02}Z"));
            }
            if let Some(v) = report.draught_m {
                o.f("draught", v, 1);
            }
            if let Some(v) = &report.destination {
                o.s("destination", v);
            }
            if let Some(v) = report.dte {
                o.u("dte", u8::from(v));
            }
        }
        AisMessage::AidToNavigation(a) => {
            o.u("aid_type", a.aid_type);
            o.s("name", &a.name);
            o.f("lon", a.lon_deg, 7);
            o.f("lat", a.lat_deg, 7);
            o.b("accuracy", a.accuracy);
            o.u("to_bow", a.to_bow);
            o.u("to_stern", a.to_stern);
            o.u("to_port", a.to_port);
            o.u("to_starboard", a.to_starboard);
            o.u("epfd", a.epfd);
            o.s("epfd_text", &epfd_text(a.epfd));
            o.u("second", a.second);
            o.u("regional", a.regional);
            o.b("off_position", a.off_position);
            o.b("raim", a.raim);
            o.b("virtual_aid", a.virtual_aid);
            o.b("assigned", a.assigned);
        }
        AisMessage::Other { .. } => {}
    }
    out.push_str("}\n");
}
