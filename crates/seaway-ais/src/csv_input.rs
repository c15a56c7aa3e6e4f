//! AIS CSV exports: the MarineCadastre schema, the Danish Maritime Authority schema (both the
//! official `# Timestamp,Type of mobile,MMSI,…` export and the lower-case
//! `datetime,mmsi,lon,lat,…` variant), and any other CSV through a [`ColumnMap`].

use crate::clean::RawFix;
use seaway_core::time::parse_utc_ms;
use seaway_core::track::{ShipClass, VesselStatic};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Read;

/// Which column holds what. Names are matched case-insensitively, after trimming and dropping
/// a leading `#`. Only `time`, `mmsi`, `lat` and `lon` are required.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColumnMap {
    pub time: Option<String>,
    pub mmsi: Option<String>,
    pub lat: Option<String>,
    pub lon: Option<String>,
    pub sog: Option<String>,
    pub cog: Option<String>,
    pub heading: Option<String>,
    pub status: Option<String>,
    pub name: Option<String>,
    pub ship_type: Option<String>,
    pub length: Option<String>,
    pub beam: Option<String>,
    pub draught: Option<String>,
    pub imo: Option<String>,
    pub callsign: Option<String>,
}

const FIELDS: [&str; 15] = [
    "time",
    "mmsi",
    "lat",
    "lon",
    "sog",
    "cog",
    "heading",
    "status",
    "name",
    "ship_type",
    "length",
    "beam",
    "draught",
    "imo",
    "callsign",
];

/// Header aliases of the known schemas, per field, in the order of [`FIELDS`].
const ALIASES: [&[&str]; 15] = [
    &[
        "basedatetime",
        "timestamp",
        "datetime",
        "time",
        "date_time",
        "ts",
        "utc",
    ],
    &["mmsi"],
    &["lat", "latitude"],
    &["lon", "longitude", "long", "lng"],
    &["sog", "speed"],
    &["cog", "course"],
    &["heading", "true_heading", "hdg"],
    &[
        "status",
        "navigational status",
        "navigational_status",
        "nav_status",
    ],
    &["vesselname", "name", "shipname", "vessel_name"],
    &[
        "vesseltype",
        "ship type",
        "shiptype",
        "ship_type",
        "vessel_type",
    ],
    &["length", "loa"],
    &["width", "beam"],
    &["draft", "draught"],
    &["imo"],
    &["callsign", "call_sign"],
];

impl ColumnMap {
    /// Parses `time=ts,mmsi=id,lat=y,lon=x` (the `--columns` flag).
    pub fn parse_pairs(s: &str) -> Result<ColumnMap, String> {
        let mut m = ColumnMap::default();
        for pair in s.split(',').filter(|p| !p.trim().is_empty()) {
            let (k, v) = pair
                .split_once('=')
                .ok_or_else(|| format!("`{pair}`: expected FIELD=COLUMN"))?;
            m.set(k.trim(), v.trim())?;
        }
        Ok(m)
    }

    /// Parses a TOML table of `field = "column"` lines.
    pub fn from_toml(text: &str) -> Result<ColumnMap, String> {
        toml::from_str(text).map_err(|e| e.to_string())
    }

    fn set(&mut self, k: &str, v: &str) -> Result<(), String> {
        let slot = match k {
            "time" => &mut self.time,
            "mmsi" => &mut self.mmsi,
            "lat" => &mut self.lat,
            "lon" => &mut self.lon,
            "sog" => &mut self.sog,
            "cog" => &mut self.cog,
            "heading" => &mut self.heading,
            "status" => &mut self.status,
            "name" => &mut self.name,
            "ship_type" => &mut self.ship_type,
            "length" => &mut self.length,
            "beam" => &mut self.beam,
            "draught" => &mut self.draught,
            "imo" => &mut self.imo,
            "callsign" => &mut self.callsign,
            _ => {
                return Err(format!(
                    "unknown field `{k}` (known: {})",
                    FIELDS.join(", ")
                ))
            }
        };
        *slot = Some(v.to_string());
        Ok(())
    }

    fn get(&self, i: usize) -> Option<&String> {
        [
            &self.time,
            &self.mmsi,
            &self.lat,
            &self.lon,
            &self.sog,
            &self.cog,
            &self.heading,
            &self.status,
            &self.name,
            &self.ship_type,
            &self.length,
            &self.beam,
            &self.draught,
            &self.imo,
            &self.callsign,
        ][i]
            .as_ref()
    }
}

fn norm(h: &str) -> String {
    h.trim().trim_start_matches('#').trim().to_ascii_lowercase()
}

/// Column indices resolved against one file's header.
#[derive(Debug, Clone)]
pub struct Resolved {
    idx: [Option<usize>; 15],
    pub schema: &'static str,
}

impl Resolved {
    /// Resolves the header: explicit map entries first, then the known schemas' aliases.
    pub fn new(header: &[String], map: &ColumnMap) -> Result<Resolved, String> {
        let names: Vec<String> = header.iter().map(|h| norm(h)).collect();
        let mut idx = [None; 15];
        for (i, slot) in idx.iter_mut().enumerate() {
            if let Some(col) = map.get(i) {
                let want = norm(col);
                *slot = Some(names.iter().position(|n| *n == want).ok_or_else(|| {
                    format!(
                        "column `{col}` (given for `{}`) is not in the header [{}]",
                        FIELDS[i],
                        header.join(",")
                    )
                })?);
            } else {
                *slot = ALIASES[i]
                    .iter()
                    .find_map(|a| names.iter().position(|n| n == a));
            }
        }
        let missing: Vec<&str> = (0..4)
            .filter(|&i| idx[i].is_none())
            .map(|i| FIELDS[i])
            .collect();
        if !missing.is_empty() {
            return Err(format!(
                "no column for {} in header [{}]; name them with --columns {}=COLUMN,… or a --columns-file",
                missing.join(", "),
                header.join(","),
                missing[0]
            ));
        }
        let schema = if names.iter().any(|n| n == "basedatetime") {
            "marinecadastre"
        } else if names.iter().any(|n| n == "type of mobile")
            || (names.first().map(|n| n == "datetime").unwrap_or(false)
                && names.iter().any(|n| n == "navigational_status"))
        {
            "dma"
        } else {
            "mapped"
        };
        Ok(Resolved { idx, schema })
    }
}

/// Named, counted reasons a CSV row was skipped.
pub const CSV_MALFORMED: &str = "csv_malformed";
pub const CSV_BAD_TIME: &str = "csv_bad_time";
pub const CSV_BAD_MMSI: &str = "csv_bad_mmsi";
pub const CSV_BAD_POSITION: &str = "csv_bad_position";

/// What one CSV file yielded.
#[derive(Debug, Default)]
pub struct CsvOutput {
    pub rows: u64,
    /// The read error that ended the file early (a truncated gzip stream, say).
    pub io_error: Option<String>,
    pub schema: &'static str,
    pub rejected: BTreeMap<&'static str, u64>,
}

fn status_code(s: &str) -> Option<u8> {
    let s = s.trim();
    if s.is_empty() {
        return None;
    }
    if let Ok(v) = s.parse::<u8>() {
        return (v <= 15).then_some(v);
    }
    let l = s.to_ascii_lowercase();
    (0u8..16)
        .find(|&c| crate::gpsd::status_text(c).eq_ignore_ascii_case(&l))
        .or(match l.as_str() {
            "unknown value" | "unknown" => Some(15),
            "restricted manoeuverability" | "restricted maneuverability" => Some(3),
            _ => None,
        })
}

fn num(s: &[u8]) -> Option<f64> {
    let s = std::str::from_utf8(s).ok()?.trim();
    if s.is_empty() {
        return None;
    }
    s.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// Reads CSV rows from `input`, handing each fix and each row's static data to the callbacks.
pub fn read_csv<R: Read>(
    input: R,
    map: &ColumnMap,
    mut on_fix: impl FnMut(RawFix),
    mut on_static: impl FnMut(u32, VesselStatic),
) -> Result<CsvOutput, String> {
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .has_headers(true)
        .from_reader(input);
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| format!("cannot read the CSV header: {e}"))?
        .iter()
        .map(|s| s.to_string())
        .collect();
    let r = Resolved::new(&header, map)?;
    let mut out = CsvOutput {
        schema: r.schema,
        ..Default::default()
    };
    let mut rec = csv::ByteRecord::new();
    let mut last_static: Option<(u32, VesselStatic)> = None;
    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) if matches!(e.kind(), csv::ErrorKind::Io(_)) => {
                out.io_error = Some(format!("input ends early at row {}: {e}", out.rows + 1));
                break;
            }
            Err(_) => {
                out.rows += 1;
                *out.rejected.entry(CSV_MALFORMED).or_default() += 1;
                continue;
            }
        }
        out.rows += 1;
        if rec.len() < 4 || r.idx[..4].iter().any(|i| i.is_some_and(|j| j >= rec.len())) {
            *out.rejected.entry(CSV_MALFORMED).or_default() += 1;
            continue;
        }
        let fix = match row_fix(&r, &rec) {
            Ok(f) => f,
            Err(reason) => {
                *out.rejected.entry(reason).or_default() += 1;
                continue;
            }
        };
        let mmsi = fix.mmsi;
        on_fix(fix);
        let st = row_static(&r, &rec);
        // Exports repeat the static columns on every row: hand them on only when they change.
        if st != VesselStatic::default()
            && last_static
                .as_ref()
                .is_none_or(|(m, s)| *m != mmsi || *s != st)
        {
            on_static(mmsi, st.clone());
            last_static = Some((mmsi, st));
        }
    }
    Ok(out)
}

/// Field `i` of the column map in a row ("" where the file has no such column).
fn field<'a>(r: &Resolved, rec: &'a csv::ByteRecord, i: usize) -> &'a [u8] {
    r.idx[i].and_then(|j| rec.get(j)).unwrap_or(b"")
}

/// The row's position fix, or the reason it has none (a rejection counter's name).
fn row_fix(r: &Resolved, rec: &csv::ByteRecord) -> Result<RawFix, &'static str> {
    let Some(time_ms) = std::str::from_utf8(field(r, rec, 0))
        .ok()
        .and_then(parse_utc_ms)
    else {
        return Err(CSV_BAD_TIME);
    };
    let Some(mmsi) = num(field(r, rec, 1))
        .filter(|m| *m >= 1.0 && *m < 1e9 && m.fract() == 0.0)
        .map(|m| m as u32)
    else {
        return Err(CSV_BAD_MMSI);
    };
    let (Some(lat), Some(lon)) = (num(field(r, rec, 2)), num(field(r, rec, 3))) else {
        return Err(CSV_BAD_POSITION);
    };
    let heading = num(field(r, rec, 6));
    Ok(RawFix::new(
        mmsi,
        time_ms,
        lat,
        lon,
        num(field(r, rec, 4)),
        num(field(r, rec, 5)),
        heading,
        std::str::from_utf8(field(r, rec, 7))
            .ok()
            .and_then(status_code),
    ))
}

/// The row's static columns (name, type, dimensions, IMO, call sign), implausible values out.
fn row_static(r: &Resolved, rec: &csv::ByteRecord) -> VesselStatic {
    let text = |i: usize| {
        std::str::from_utf8(field(r, rec, i))
            .ok()
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
    };
    let ship_type = text(9).map(|t| match t.parse::<u32>() {
        Ok(code) => code,
        Err(_) => ShipClass::from_label(&t).ais_code(),
    });
    VesselStatic {
        name: text(8),
        ship_type: ship_type.filter(|t| *t > 0),
        length_m: num(field(r, rec, 10)).filter(|v| *v > 0.0 && *v < 600.0),
        beam_m: num(field(r, rec, 11)).filter(|v| *v > 0.0 && *v < 100.0),
        draught_m: num(field(r, rec, 12)).filter(|v| *v > 0.0 && *v < 30.0),
        imo: text(13)
            .and_then(|s| s.trim_start_matches("IMO").parse::<u32>().ok())
            .filter(|v| *v > 0),
        callsign: text(14),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn explicit_maps_and_errors() {
        let m = ColumnMap::parse_pairs("time=ts,mmsi=id,lat=y,lon=x,sog=speed_kn").unwrap();
        assert_eq!(m.time.as_deref(), Some("ts"));
        assert!(ColumnMap::parse_pairs("colour=red").is_err());
        let t = ColumnMap::from_toml("time = \"ts\"\nmmsi = \"id\"\n").unwrap();
        assert_eq!(t.mmsi.as_deref(), Some("id"));
        let data =
            "ts,id,y,x,speed_kn\n2024-02-08T00:00:00Z,123456789,5.5,80.1,12.5\nbad,1,2,3,4\n";
        let mut fixes = Vec::new();
        let out = read_csv(data.as_bytes(), &m, |f| fixes.push(f), |_, _| {}).unwrap();
        assert_eq!(out.rows, 2);
        assert_eq!(fixes.len(), 1);
        assert_eq!(out.rejected[CSV_BAD_TIME], 1);
        let err = read_csv(
            "a,b,c\n1,2,3\n".as_bytes(),
            &ColumnMap::default(),
            |_| {},
            |_, _| {},
        )
        .unwrap_err();
        assert!(err.contains("no column for time, mmsi, lat, lon"), "{err}");
    }

    #[test]
    fn official_dma_export() {
        let data = "# Timestamp,Type of mobile,MMSI,Latitude,Longitude,Navigational status,ROT,SOG,COG,Heading,IMO,Callsign,Name,Ship type,Cargo type,Width,Length\n\
                    01/11/2022 00:00:00,Class A,219000001,55.5,10.5,Moored,,0.0,12.3,511,Unknown,OXAB2,TEST,Cargo,,20,120\n";
        let mut fixes = Vec::new();
        let mut statics = Vec::new();
        let out = read_csv(
            data.as_bytes(),
            &ColumnMap::default(),
            |f| fixes.push(f),
            |m, s| statics.push((m, s)),
        )
        .unwrap();
        assert_eq!(out.schema, "dma");
        assert_eq!(fixes[0].status, Some(5));
        assert_eq!(statics[0].1.ship_type, Some(70));
        assert_eq!(statics[0].1.length_m, Some(120.0));
    }
}
