//! JSON lines in gpsd's vocabulary (`gpsdecode -j`): the same field names, units and printed
//! precision, so tools written against gpsd read seaway's output unchanged. Fields gpsd does
//! not print (`partno`, `rx_time`, `talker`) are extras.

use crate::message::{AisMessage, PositionExtra, PositionReport, StaticReport};
use crate::nmea::Decoded;
use seaway_core::time::format_utc;
use std::borrow::Cow;
use std::fmt::Write;

/// A key of a JSON object after its first, with its comma and colon, made at compile time.
macro_rules! k {
    ($name:literal) => {
        Key(concat!(",\"", $name, "\":"))
    };
}

/// A key made by `k!`: only those reach the output, so none lacks its quotes and colon.
#[derive(Clone, Copy)]
struct Key(&'static str);

struct Obj<'a> {
    out: &'a mut String,
}

/// The unsigned integers gpsd's fields hold, by value or by reference.
trait Uint: Copy {
    fn as_u64(self) -> u64;
}
macro_rules! uint {
    ($($t:ty),*) => {$(
        impl Uint for $t {
            fn as_u64(self) -> u64 {
                u64::from(self)
            }
        }
        impl Uint for &$t {
            fn as_u64(self) -> u64 {
                u64::from(*self)
            }
        }
    )*};
}
uint!(u8, u16, u32);

impl<'a> Obj<'a> {
    /// A key as `k!` spells it (`,"name":`), one copy.
    fn key(&mut self, k: Key) {
        self.out.push_str(k.0);
    }
    fn u(&mut self, k: Key, v: impl Uint) {
        self.key(k);
        self.out.push_str(itoa::Buffer::new().format(v.as_u64()));
    }
    fn b(&mut self, k: Key, v: bool) {
        self.key(k);
        self.out.push_str(if v { "true" } else { "false" });
    }
    fn f(&mut self, k: Key, v: f64, decimals: usize) {
        self.key(k);
        push_fixed(self.out, v, decimals);
    }
    fn s(&mut self, k: Key, v: &str) {
        self.key(k);
        push_str_json(self.out, v);
    }
    /// A string of this module's own tables, which need no escapes.
    fn text(&mut self, k: Key, v: &str) {
        debug_assert!(v.bytes().all(|c| c >= 0x20 && c != b'"' && c != b'\\'));
        self.key(k);
        self.out.push('"');
        self.out.push_str(v);
        self.out.push('"');
    }
}

/// `v` with `d` decimals, as `format!("{v:.d$}")` prints it: by integer arithmetic when the
/// rounding is unambiguous (the scaled value is not within 1e-6 of a half, and the result is
/// not a negative zero), else through `format!` itself.
fn push_fixed(out: &mut String, v: f64, d: usize) {
    const SCALE: [u64; 8] = [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000];
    if d < SCALE.len() && v.is_finite() && v.abs() < 1e9 {
        let x = v * SCALE[d] as f64;
        // `x.floor()` without libm's call (|x| < 1e16 fits an i64 exactly).
        let t = x as i64;
        let fl = (t - i64::from((t as f64) > x)) as f64;
        let frac = x - fl;
        if (frac - 0.5).abs() > 1e-6 {
            let n = (if frac > 0.5 { fl + 1.0 } else { fl }) as i64;
            if n != 0 || !v.is_sign_negative() {
                if n < 0 {
                    out.push('-');
                }
                // The digits once, the point put in among them (no division by the scale).
                let mut ib = itoa::Buffer::new();
                let digits = ib.format(n.unsigned_abs());
                if d == 0 {
                    out.push_str(digits);
                } else if digits.len() > d {
                    let (int, frac) = digits.split_at(digits.len() - d);
                    out.push_str(int);
                    out.push('.');
                    out.push_str(frac);
                } else {
                    out.push_str("0.");
                    out.push_str(&"0000000"[..d - digits.len()]);
                    out.push_str(digits);
                }
                return;
            }
        }
    }
    let _ = write!(out, "{v:.d$}");
}

/// A JSON string: quotes, backslashes and control characters escaped.
fn push_str_json(out: &mut String, v: &str) {
    out.push('"');
    if v.bytes().all(|c| c >= 0x20 && c != b'"' && c != b'\\') {
        out.push_str(v);
    } else {
        for c in v.chars() {
            match c {
                '"' => out.push_str("\\\""),
                '\\' => out.push_str("\\\\"),
                c if (c as u32) < 0x20 => {
                    let _ = write!(out, "\\u{:04x}", c as u32);
                }
                c => out.push(c),
            }
        }
    }
    out.push('"');
}

/// `v` with leading zeros to `width` digits (at most 4), as `format!("{v:0width$}")`.
fn push_padded(out: &mut String, v: u64, width: usize) {
    if width == 2 && v < 100 {
        // The common case (dates and times), without itoa.
        out.push(char::from(b'0' + (v / 10) as u8));
        out.push(char::from(b'0' + (v % 10) as u8));
        return;
    }
    let mut ib = itoa::Buffer::new();
    let digits = ib.format(v);
    out.push_str(&"0000"[..width.min(4).saturating_sub(digits.len())]);
    out.push_str(digits);
}

/// A UTC time as `format_utc` prints it (`2010-06-11T11:46:07Z`, milliseconds when there are
/// any), written without allocating.
fn push_utc(out: &mut String, ms: i64) {
    if !(0..253_402_300_800_000).contains(&ms) {
        out.push_str(&format_utc(ms));
        return;
    }
    let (days, in_day) = (ms.div_euclid(86_400_000), ms.rem_euclid(86_400_000));
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let two = |out: &mut String, v: i64| push_padded(out, v as u64, 2);
    out.push_str(itoa::Buffer::new().format(year));
    out.push('-');
    two(out, month);
    out.push('-');
    two(out, day);
    out.push('T');
    let s = in_day / 1000;
    two(out, s / 3600);
    out.push(':');
    two(out, s / 60 % 60);
    out.push(':');
    two(out, s % 60);
    let milli = in_day % 1000;
    if milli != 0 {
        out.push('.');
        out.push((b'0' + (milli / 100) as u8) as char);
        two(out, milli % 100);
    }
    out.push('Z');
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

pub fn epfd_text(e: u8) -> Cow<'static, str> {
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
        0..=8 => Cow::Borrowed(T[usize::from(e)]),
        15 => Cow::Borrowed("Internal GNSS"),
        _ => Cow::Owned(format!("Reserved ({e})")),
    }
}

/// The two parts of a ship type's text that has a hazard category: the base and the category.
fn hazard_parts(base: &'static str, d: u8) -> [&'static str; 2] {
    const CATEGORY: [&str; 4] = [
        " - Hazardous category A",
        " - Hazardous category B",
        " - Hazardous category C",
        " - Hazardous category D",
    ];
    [
        base,
        match d {
            0 => " - all ships of this type",
            1..=4 => CATEGORY[usize::from(d - 1)],
            9 => " - No additional information",
            _ => " - Reserved for future use",
        },
    ]
}

/// [`shiptype_text`] as a JSON string, written without allocating for the common types.
fn push_shiptype(out: &mut String, t: u8) {
    let base = match t {
        20..=29 => Some(("Wing in ground (WIG)", t - 20)),
        40..=49 => Some(("High speed craft (HSC)", t - 40)),
        60..=69 => Some(("Passenger", t - 60)),
        70..=79 => Some(("Cargo", t - 70)),
        80..=89 => Some(("Tanker", t - 80)),
        90..=99 => Some(("Other Type", t - 90)),
        _ => None,
    };
    match base {
        Some((b, d)) => {
            out.push('"');
            for part in hazard_parts(b, d) {
                out.push_str(part);
            }
            out.push('"');
        }
        None => push_str_json(out, &shiptype_text(t)),
    }
}

/// ITU-R M.1371 table 53 in gpsd's wording.
pub fn shiptype_text(t: u8) -> Cow<'static, str> {
    let hazard = |base: &'static str, d: u8| -> Cow<'static, str> {
        let [a, b] = hazard_parts(base, d);
        Cow::Owned(format!("{a}{b}"))
    };
    match t {
        0 => Cow::Borrowed("Not available"),
        1..=19 => Cow::Borrowed("Reserved for future use"),
        20..=29 => hazard("Wing in ground (WIG)", t - 20),
        30 => Cow::Borrowed("Fishing"),
        31 => Cow::Borrowed("Towing"),
        32 => Cow::Borrowed("Towing: length exceeds 200m or breadth exceeds 25m"),
        33 => Cow::Borrowed("Dredging or underwater ops"),
        34 => Cow::Borrowed("Diving ops"),
        35 => Cow::Borrowed("Military ops"),
        36 => Cow::Borrowed("Sailing"),
        37 => Cow::Borrowed("Pleasure Craft"),
        38 | 39 => Cow::Borrowed("Reserved"),
        40..=49 => hazard("High speed craft (HSC)", t - 40),
        50 => Cow::Borrowed("Pilot Vessel"),
        51 => Cow::Borrowed("Search and Rescue vessel"),
        52 => Cow::Borrowed("Tug"),
        53 => Cow::Borrowed("Port Tender"),
        54 => Cow::Borrowed("Anti-pollution equipment"),
        55 => Cow::Borrowed("Law Enforcement"),
        56 | 57 => Cow::Borrowed("Spare - Local Vessel"),
        58 => Cow::Borrowed("Medical Transport"),
        59 => Cow::Borrowed("Ship according to RR Resolution No. 18"),
        60..=69 => hazard("Passenger", t - 60),
        70..=79 => hazard("Cargo", t - 70),
        80..=89 => hazard("Tanker", t - 80),
        90..=99 => hazard("Other Type", t - 90),
        _ => Cow::Borrowed("Unknown"),
    }
}

/// gpsd's rate of turn: `n/a`, `fastright`, `fastleft`, or degrees per minute with two
/// decimals, as a JSON string.
fn push_turn(out: &mut String, t: i8) {
    out.push('"');
    match t {
        -128 => out.push_str("n/a"),
        127 => out.push_str("fastright"),
        -127 => out.push_str("fastleft"),
        r => {
            let rot = f64::from(r) / 4.733;
            push_fixed(out, rot * rot * rot.signum(), 2);
        }
    }
    out.push('"');
}

fn position(o: &mut Obj, p: &PositionReport) {
    let long_range = matches!(p.extra, PositionExtra::LongRange { .. });
    let sar = matches!(p.extra, PositionExtra::Sar { .. });
    if let Some(s) = p.status {
        o.u(k!("status"), s);
        o.text(k!("status_text"), status_text(s));
    }
    if let Some(t) = p.turn {
        o.key(k!("turn"));
        push_turn(o.out, t);
    }
    match p.extra {
        PositionExtra::ClassB { reserved, .. } | PositionExtra::ClassBExtended { reserved, .. } => {
            o.u(k!("reserved"), reserved)
        }
        PositionExtra::Sar { alt_m, .. } => o.u(k!("alt"), alt_m),
        _ => {}
    }
    if long_range || sar {
        o.u(k!("speed"), p.speed_kn as u32);
    } else {
        o.f(k!("speed"), p.speed_kn, 1);
    }
    o.b(k!("accuracy"), p.accuracy);
    let d = if long_range { 4 } else { 7 };
    o.f(k!("lon"), p.lon_deg, d);
    o.f(k!("lat"), p.lat_deg, d);
    if long_range {
        o.u(k!("course"), p.course_deg as u32);
    } else {
        o.f(k!("course"), p.course_deg, 1);
    }
    if let Some(h) = p.heading_deg {
        o.u(k!("heading"), h);
    }
    if let Some(s) = p.second {
        o.u(k!("second"), s);
    }
    if let Some(m) = p.maneuver {
        o.u(k!("maneuver"), m);
    }
    o.b(k!("raim"), p.raim);
    if let Some(r) = p.radio {
        o.u(k!("radio"), r);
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
            o.u(k!("regional"), regional);
            o.b(k!("cs"), *cs);
            o.b(k!("display"), *display);
            o.b(k!("dsc"), *dsc);
            o.b(k!("band"), *band);
            o.b(k!("msg22"), *msg22);
            o.b(k!("assigned"), *assigned);
        }
        PositionExtra::ClassBExtended {
            regional,
            statics,
            epfd,
            dte,
            assigned,
            ..
        } => {
            o.u(k!("regional"), regional);
            statics_fields(o, statics);
            o.u(k!("epfd"), epfd);
            o.text(k!("epfd_text"), &epfd_text(*epfd));
            o.u(k!("dte"), u8::from(*dte));
            o.b(k!("assigned"), *assigned);
        }
        PositionExtra::LongRange { gnss } => o.b(k!("gnss"), *gnss),
        PositionExtra::Sar {
            regional,
            dte,
            assigned,
            ..
        } => {
            o.u(k!("regional"), regional);
            o.u(k!("dte"), u8::from(*dte));
            o.b(k!("assigned"), *assigned);
        }
    }
}

fn statics_fields(o: &mut Obj, r: &StaticReport) {
    if let Some(p) = r.partno {
        o.u(k!("partno"), p);
    }
    if let Some(v) = r.ais_version {
        o.u(k!("ais_version"), v);
    }
    if let Some(v) = r.imo {
        o.u(k!("imo"), v);
    }
    if let Some(v) = &r.callsign {
        o.s(k!("callsign"), v);
    }
    if let Some(v) = &r.shipname {
        o.s(k!("shipname"), v);
    }
    if let Some(v) = r.shiptype {
        o.u(k!("shiptype"), v);
        o.key(k!("shiptype_text"));
        push_shiptype(o.out, v);
    }
    if let Some(v) = &r.vendorid {
        o.s(k!("vendorid"), v);
    }
    if let Some(v) = r.model {
        o.u(k!("model"), v);
    }
    if let Some(v) = r.serial {
        o.u(k!("serial"), v);
    }
    if let Some(v) = r.mothership_mmsi {
        o.u(k!("mothership_mmsi"), v);
    }
    if let Some(v) = r.to_bow {
        o.u(k!("to_bow"), v);
    }
    if let Some(v) = r.to_stern {
        o.u(k!("to_stern"), v);
    }
    if let Some(v) = r.to_port {
        o.u(k!("to_port"), v);
    }
    if let Some(v) = r.to_starboard {
        o.u(k!("to_starboard"), v);
    }
}

/// Appends one decoded message as a gpsd-style JSON object and a newline to `out`.
pub fn write_json(out: &mut String, d: &Decoded) {
    let h = d.message.header();
    let mut ib = itoa::Buffer::new();
    out.push_str("{\"class\":\"AIS\",\"type\":");
    out.push_str(ib.format(h.msg_type));
    out.push_str(",\"repeat\":");
    out.push_str(ib.format(h.repeat));
    out.push_str(",\"mmsi\":");
    out.push_str(ib.format(h.mmsi));
    out.push_str(",\"scaled\":true");
    let mut o = Obj { out };
    o.s(k!("talker"), std::str::from_utf8(&d.talker).unwrap_or("??"));
    if let Some(t) = d.time_ms {
        o.key(k!("rx_time"));
        o.out.push('"');
        push_utc(o.out, t);
        o.out.push('"');
    }
    match &d.message {
        AisMessage::Position(p) => position(&mut o, p),
        AisMessage::BaseStation(b) => {
            // `{:04}-{:02}-{:02}T{:02}:{:02}:{:02}Z`, without `format!`.
            o.key(k!("timestamp"));
            let out = &mut *o.out;
            out.push('"');
            push_padded(out, u64::from(b.year), 4);
            for (sep, v) in [
                ('-', b.month),
                ('-', b.day),
                ('T', b.hour),
                (':', b.minute),
                (':', b.second),
            ] {
                out.push(sep);
                push_padded(out, u64::from(v), 2);
            }
            out.push_str("Z\"");
            o.b(k!("accuracy"), b.accuracy);
            o.f(k!("lon"), b.lon_deg, 7);
            o.f(k!("lat"), b.lat_deg, 7);
            o.u(k!("epfd"), b.epfd);
            o.text(k!("epfd_text"), &epfd_text(b.epfd));
            o.b(k!("raim"), b.raim);
            o.u(k!("radio"), b.radio);
        }
        AisMessage::Static { report, .. } => {
            statics_fields(&mut o, report);
            if let Some(e) = report.epfd {
                o.u(k!("epfd"), e);
                o.text(k!("epfd_text"), &epfd_text(e));
            }
            if let Some((mo, da, ho, mi)) = report.eta {
                // `{mo:02}-{da:02}T{ho:02}:{mi:02}Z`, without `format!`.
                o.key(k!("eta"));
                let out = &mut *o.out;
                out.push('"');
                for (i, v) in [mo, da, ho, mi].into_iter().enumerate() {
                    if i > 0 {
                        out.push(['-', 'T', ':'][i - 1]);
                    }
                    push_padded(out, u64::from(v), 2);
                }
                out.push_str("Z\"");
            }
            if let Some(v) = report.draught_m {
                o.f(k!("draught"), v, 1);
            }
            if let Some(v) = &report.destination {
                o.s(k!("destination"), v);
            }
            if let Some(v) = report.dte {
                o.u(k!("dte"), u8::from(v));
            }
        }
        AisMessage::AidToNavigation(a) => {
            o.u(k!("aid_type"), a.aid_type);
            o.s(k!("name"), &a.name);
            o.f(k!("lon"), a.lon_deg, 7);
            o.f(k!("lat"), a.lat_deg, 7);
            o.b(k!("accuracy"), a.accuracy);
            o.u(k!("to_bow"), a.to_bow);
            o.u(k!("to_stern"), a.to_stern);
            o.u(k!("to_port"), a.to_port);
            o.u(k!("to_starboard"), a.to_starboard);
            o.u(k!("epfd"), a.epfd);
            o.text(k!("epfd_text"), &epfd_text(a.epfd));
            o.u(k!("second"), a.second);
            o.u(k!("regional"), a.regional);
            o.b(k!("off_position"), a.off_position);
            o.b(k!("raim"), a.raim);
            o.b(k!("virtual_aid"), a.virtual_aid);
            o.b(k!("assigned"), a.assigned);
        }
        AisMessage::Other { .. } => {}
    }
    out.push_str("}\n");
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The fast fixed-point writer prints what `format!("{v:.d$}")` prints, on the scaled
    /// integers AIS fields come from, on halves (which `format!` rounds to even) and on
    /// arbitrary values, negative zero included.
    #[test]
    fn fixed_point_matches_format() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut values: Vec<f64> = vec![0.0, -0.0, -0.04, 0.05, 0.15, 0.25, 2.5, -2.5, 1e-9];
        for _ in 0..20_000 {
            let raw: i64 = rng.random_range(-108_000_000..108_000_000);
            values.push(raw as f64 / 600_000.0);
            values.push(raw as f64 / 600.0);
            values.push((raw % 1024) as f64 / 10.0);
            values.push(rng.random_range(-1e6..1e6));
        }
        for v in values {
            for d in [0, 1, 2, 4, 7] {
                let mut s = String::new();
                push_fixed(&mut s, v, d);
                assert_eq!(s, format!("{v:.d$}"), "{v} with {d} decimals");
            }
        }
    }

    /// The allocation-free UTC writer prints what `format_utc` prints.
    #[test]
    fn utc_matches_format_utc() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut times = vec![0, 951_782_400_000, 1_276_256_767_000, 4_102_444_799_999];
        for _ in 0..20_000 {
            times.push(rng.random_range(0..4_102_444_800_000));
            times.push(rng.random_range(0..4_102_444_800i64) * 1000);
        }
        for t in times {
            let mut s = String::new();
            push_utc(&mut s, t);
            assert_eq!(s, format_utc(t), "{t}");
        }
    }

    #[test]
    fn strings_are_escaped() {
        let mut s = String::new();
        push_str_json(&mut s, "a\"b\\c\u{1}d");
        assert_eq!(s, "\"a\\\"b\\\\c\\u0001d\"");
    }
}
