//! Operational records (hourly noon-report style): one struct, one CSV layout, strict reading.
//!
//! Required columns: `vessel_id`, `timestamp` (ISO 8601, UTC), `lat`, `lon`, `distance_nm`,
//! `sog_kn`, `loa_m`, `beam_m`, `gt`, `ship_type`, `fcr_mt_per_h`. Optional: `stw_kn`,
//! `current_kn` (current along track; SOG − STW when absent), `mode` (`sea`, `port`, `anchor`),
//! `wave_height_m`, `fouling_pct`, `load_frac` (cargo carried as a fraction of capacity, 0 in
//! ballast), and the four fuels `hfo_t`, `lsfo_t`, `do_t`, `lsgo_t`
//! (tonnes in the record's hour; their sum is `fcr_mt_per_h`).

use crate::ship::FuelShipType;
use seaway_core::io::AtomicFile;
use seaway_core::time::{format_utc, parse_utc_ms, UnixMs};
use serde::{Deserialize, Serialize};
use std::io::Read;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    Sea,
    Port,
    Anchor,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Sea => "sea",
            Mode::Port => "port",
            Mode::Anchor => "anchor",
        }
    }
    fn parse(s: &str) -> Option<Mode> {
        match s.trim().to_ascii_lowercase().as_str() {
            "sea" | "at_sea" => Some(Mode::Sea),
            "port" | "berth" => Some(Mode::Port),
            "anchor" | "anchorage" => Some(Mode::Anchor),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    pub vessel_id: u32,
    pub time_ms: UnixMs,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub distance_nm: f64,
    pub sog_kn: f64,
    pub stw_kn: Option<f64>,
    /// Current component along the track, knots (positive: with the ship).
    pub current_kn: Option<f64>,
    pub loa_m: f64,
    pub beam_m: f64,
    pub gt: f64,
    pub ship_type: FuelShipType,
    pub mode: Option<Mode>,
    pub wave_height_m: Option<f64>,
    pub fouling_pct: Option<f64>,
    /// Cargo carried as a fraction of capacity (0: in ballast, 1: fully laden).
    pub load_frac: Option<f64>,
    pub hfo_t: Option<f64>,
    pub lsfo_t: Option<f64>,
    pub do_t: Option<f64>,
    pub lsgo_t: Option<f64>,
    pub fcr_mt_per_h: f64,
}

impl Record {
    /// Speed through water: the reported one, or SOG minus the current along track, or SOG.
    pub fn stw(&self) -> f64 {
        self.stw_kn
            .unwrap_or_else(|| self.sog_kn - self.current_kn.unwrap_or(0.0))
    }
    pub fn current_along(&self) -> f64 {
        self.current_kn
            .unwrap_or_else(|| self.stw_kn.map(|s| self.sog_kn - s).unwrap_or(0.0))
    }
    /// CO2 of the record's hour, t, with the IMO factors (HFO; LSFO as LFO; DO and LSGO as MGO).
    /// Without the fuel split, all fuel counts as HFO.
    pub fn co2_t(&self) -> f64 {
        use crate::ship::*;
        match (self.hfo_t, self.lsfo_t, self.do_t, self.lsgo_t) {
            (None, None, None, None) => self.fcr_mt_per_h * CO2_PER_T_HFO,
            (h, l, d, g) => {
                h.unwrap_or(0.0) * CO2_PER_T_HFO
                    + l.unwrap_or(0.0) * CO2_PER_T_LFO
                    + (d.unwrap_or(0.0) + g.unwrap_or(0.0)) * CO2_PER_T_MGO
            }
        }
    }
}

pub const COLUMNS: [&str; 22] = [
    "vessel_id",
    "timestamp",
    "lat",
    "lon",
    "distance_nm",
    "sog_kn",
    "stw_kn",
    "current_kn",
    "loa_m",
    "beam_m",
    "gt",
    "ship_type",
    "mode",
    "wave_height_m",
    "fouling_pct",
    "load_frac",
    "hfo_t",
    "lsfo_t",
    "do_t",
    "lsgo_t",
    "fcr_mt_per_h",
    "co2_t",
];
const REQUIRED: [&str; 11] = [
    "vessel_id",
    "timestamp",
    "lat",
    "lon",
    "distance_nm",
    "sog_kn",
    "loa_m",
    "beam_m",
    "gt",
    "ship_type",
    "fcr_mt_per_h",
];

#[derive(Debug, thiserror::Error)]
pub enum RecordsError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: line {line}: {msg}")]
    Line {
        path: PathBuf,
        line: u64,
        msg: String,
    },
    #[error("{path}: line {line}, column `{column}`: {msg}")]
    Cell {
        path: PathBuf,
        line: u64,
        column: String,
        msg: String,
    },
    #[error("{path}: no records")]
    Empty { path: PathBuf },
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.6}")).unwrap_or_default()
}

/// Writes records as CSV, atomically.
pub fn write_records(path: &Path, records: &[Record]) -> Result<(), RecordsError> {
    let io = |source| RecordsError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut f = AtomicFile::create(path).map_err(io)?;
    {
        let mut w = csv::Writer::from_writer(f.writer());
        let err = |e: csv::Error| RecordsError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(e),
        };
        w.write_record(COLUMNS).map_err(err)?;
        for r in records {
            w.write_record([
                r.vessel_id.to_string(),
                format_utc(r.time_ms),
                format!("{:.5}", r.lat_deg),
                format!("{:.5}", r.lon_deg),
                format!("{:.4}", r.distance_nm),
                format!("{:.3}", r.sog_kn),
                opt(r.stw_kn.map(|v| (v * 1000.0).round() / 1000.0)),
                opt(r.current_kn.map(|v| (v * 1000.0).round() / 1000.0)),
                format!("{:.1}", r.loa_m),
                format!("{:.1}", r.beam_m),
                format!("{:.0}", r.gt),
                r.ship_type.name().to_string(),
                r.mode.map(|m| m.name().to_string()).unwrap_or_default(),
                opt(r.wave_height_m),
                opt(r.fouling_pct),
                opt(r.load_frac),
                opt(r.hfo_t),
                opt(r.lsfo_t),
                opt(r.do_t),
                opt(r.lsgo_t),
                format!("{:.6}", r.fcr_mt_per_h),
                format!("{:.6}", r.co2_t()),
            ])
            .map_err(err)?;
        }
        w.flush().map_err(io)?;
    }
    f.commit().map_err(io)
}

/// Reads records from a CSV file (optionally gzipped). Any bad cell is an error that names the
/// file, the line and the column.
pub fn read_records(path: &Path) -> Result<Vec<Record>, RecordsError> {
    let io = |source| RecordsError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut head = [0u8; 2];
    let gz = {
        let mut f = std::fs::File::open(path).map_err(io)?;
        f.read(&mut head).map_err(io)? == 2 && head == [0x1f, 0x8b]
    };
    let reader: Box<dyn Read> = if gz {
        Box::new(flate2::read::MultiGzDecoder::new(file))
    } else {
        Box::new(file)
    };
    read_records_from(reader, path)
}

pub fn read_records_from(reader: impl Read, path: &Path) -> Result<Vec<Record>, RecordsError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(reader);
    let cols = column_indices(&mut rdr, path)?;
    let mut out = Vec::new();
    let mut rec = csv::StringRecord::new();
    let mut line = 1u64;
    loop {
        match rdr.read_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => line += 1,
            Err(e) => {
                let l = e.position().map(|p| p.line()).unwrap_or(line + 1);
                return Err(RecordsError::Line {
                    path: path.to_path_buf(),
                    line: l,
                    msg: e.to_string(),
                });
            }
        }
        let row = Row {
            rec: &rec,
            cols: &cols,
            path,
            line,
        };
        let r = row.record()?;
        row.check(&r)?;
        out.push(r);
    }
    if out.is_empty() {
        return Err(RecordsError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(out)
}

/// Where each of [`COLUMNS`] stands in the file's header (the optional ones may be absent);
/// a header without every required column is refused, naming what is missing.
fn column_indices<R: Read>(
    rdr: &mut csv::Reader<R>,
    path: &Path,
) -> Result<Vec<Option<usize>>, RecordsError> {
    let p = || path.to_path_buf();
    let header: Vec<String> = match rdr.headers() {
        Ok(h) => h.iter().map(|s| s.trim().to_string()).collect(),
        Err(e) => {
            return Err(RecordsError::Line {
                path: p(),
                line: 1,
                msg: format!("unreadable header: {e}"),
            })
        }
    };
    if header.iter().all(|h| h.is_empty()) {
        return Err(RecordsError::Empty { path: p() });
    }
    let missing: Vec<&str> = REQUIRED
        .iter()
        .filter(|c| !header.iter().any(|h| h == *c))
        .copied()
        .collect();
    if !missing.is_empty() {
        return Err(RecordsError::Line {
            path: p(),
            line: 1,
            msg: format!(
                "missing column(s) {}; the header has [{}]",
                missing.join(", "),
                header.join(",")
            ),
        });
    }
    let idx = |c: &str| header.iter().position(|h| h == c);
    Ok(COLUMNS.iter().map(|c| idx(c)).collect())
}

/// One data row of a records file, read cell by cell with errors that name the file, the line
/// and the column.
struct Row<'a> {
    rec: &'a csv::StringRecord,
    cols: &'a [Option<usize>],
    path: &'a Path,
    line: u64,
}

impl Row<'_> {
    /// The text of column `i` of [`COLUMNS`] ("" where the file has no such column).
    fn cell(&self, i: usize) -> &str {
        self.cols[i]
            .and_then(|j| self.rec.get(j))
            .map(str::trim)
            .unwrap_or("")
    }

    fn bad(&self, i: usize, msg: String) -> RecordsError {
        RecordsError::Cell {
            path: self.path.to_path_buf(),
            line: self.line,
            column: COLUMNS[i].to_string(),
            msg,
        }
    }

    /// A finite number that fits the models' f32 features.
    fn num(&self, i: usize) -> Result<f64, RecordsError> {
        let s = self.cell(i);
        let v: f64 = s
            .parse()
            .map_err(|_| self.bad(i, format!("`{s}` is not a number")))?;
        if !v.is_finite() {
            return Err(self.bad(i, format!("`{s}` is not a finite number")));
        }
        // Features are f32: a larger value would reach the models as infinity.
        if v.abs() > f32::MAX as f64 {
            return Err(self.bad(i, format!("`{s}` is out of range")));
        }
        Ok(v)
    }

    /// A number, or nothing for an empty cell.
    fn onum(&self, i: usize) -> Result<Option<f64>, RecordsError> {
        if self.cell(i).is_empty() {
            Ok(None)
        } else {
            self.num(i).map(Some)
        }
    }

    /// The row as a record, each cell parsed.
    fn record(&self) -> Result<Record, RecordsError> {
        let (cell, bad) = (|i| self.cell(i), |i, m| self.bad(i, m));
        let vessel_id = cell(0)
            .parse::<u32>()
            .map_err(|_| bad(0, format!("`{}` is not a vessel id (an integer)", cell(0))))?;
        let time_ms = parse_utc_ms(cell(1))
            .ok_or_else(|| bad(1, format!("`{}` is not an ISO 8601 UTC time", cell(1))))?;
        let ship_type = FuelShipType::parse(cell(11)).ok_or_else(|| {
            bad(
                11,
                format!(
                    "`{}` is not one of {}",
                    cell(11),
                    FuelShipType::ALL.map(|t| t.name()).join(", ")
                ),
            )
        })?;
        let mode = match cell(12) {
            "" => None,
            s => Some(
                Mode::parse(s)
                    .ok_or_else(|| bad(12, format!("`{s}` is not sea, port or anchor")))?,
            ),
        };
        let (num, onum) = (|i| self.num(i), |i| self.onum(i));
        Ok(Record {
            vessel_id,
            time_ms,
            lat_deg: num(2)?,
            lon_deg: num(3)?,
            distance_nm: num(4)?,
            sog_kn: num(5)?,
            stw_kn: onum(6)?,
            current_kn: onum(7)?,
            loa_m: num(8)?,
            beam_m: num(9)?,
            gt: num(10)?,
            ship_type,
            mode,
            wave_height_m: onum(13)?,
            fouling_pct: onum(14)?,
            load_frac: onum(15)?,
            hfo_t: onum(16)?,
            lsfo_t: onum(17)?,
            do_t: onum(18)?,
            lsgo_t: onum(19)?,
            fcr_mt_per_h: num(20)?,
        })
    }

    /// The record's values in their ranges: a position on the globe, a load fraction in
    /// [0, 1], no negative distance, speed or fuel, positive ship sizes.
    fn check(&self, r: &Record) -> Result<(), RecordsError> {
        let bad = |i, m| self.bad(i, m);
        if !(-90.0..=90.0).contains(&r.lat_deg) {
            return Err(bad(
                2,
                format!("latitude {} is outside [-90, 90]", r.lat_deg),
            ));
        }
        if !(-180.0..=180.0).contains(&r.lon_deg) {
            return Err(bad(
                3,
                format!("longitude {} is outside [-180, 180]", r.lon_deg),
            ));
        }
        if let Some(l) = r.load_frac {
            if !(0.0..=1.0).contains(&l) {
                return Err(bad(15, format!("load fraction {l} is outside [0, 1]")));
            }
        }
        for (i, what, v) in [
            (4, "distance", Some(r.distance_nm)),
            (5, "speed", Some(r.sog_kn)),
            (6, "speed", r.stw_kn),
        ] {
            if let Some(v) = v.filter(|v| *v < 0.0) {
                return Err(bad(i, format!("negative {what} {v}")));
            }
        }
        for (i, v) in [(8, r.loa_m), (9, r.beam_m), (10, r.gt)] {
            if v <= 0.0 {
                return Err(bad(i, format!("{v}: a ship's size must be positive")));
            }
        }
        if r.fcr_mt_per_h < 0.0 {
            return Err(bad(20, format!("negative fuel rate {}", r.fcr_mt_per_h)));
        }
        Ok(())
    }
}

/// The records' interval, hours: the median time between consecutive records of one vessel
/// (`None` when no vessel has two records at different times). A model learns
/// `distance_nm` as the distance over this interval ([`crate::models::FuelModel::record_interval_h`]).
pub fn record_interval_h(records: &[Record]) -> Option<f64> {
    let mut by_vessel: Vec<(u32, UnixMs)> =
        records.iter().map(|r| (r.vessel_id, r.time_ms)).collect();
    by_vessel.sort_unstable();
    let mut gaps: Vec<UnixMs> = by_vessel
        .windows(2)
        .filter(|w| w[0].0 == w[1].0 && w[1].1 > w[0].1)
        .map(|w| w[1].1 - w[0].1)
        .collect();
    if gaps.is_empty() {
        return None;
    }
    let mid = gaps.len() / 2;
    let (_, median, _) = gaps.select_nth_unstable(mid);
    Some(*median as f64 / 3_600_000.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<Vec<Record>, RecordsError> {
        read_records_from(text.as_bytes(), Path::new("mine.csv"))
    }

    const HEAD: &str =
        "vessel_id,timestamp,lat,lon,distance_nm,sog_kn,loa_m,beam_m,gt,ship_type,fcr_mt_per_h\n";

    #[test]
    fn record_interval_is_the_median_gap_within_a_vessel() {
        // Noon reports of two vessels, interleaved, one of them with a 25-hour day (a clock
        // change); the gap between the two vessels' rows must not count.
        let row = |v: u32, t: &str| {
            format!("{v},{t},5.5,80.0,288.0,12.0,190,32,32000,bulk_carrier,1.1\n")
        };
        let text = [
            HEAD.to_string(),
            row(1, "2024-02-08T12:00:00Z"),
            row(2, "2024-02-08T13:00:00Z"),
            row(1, "2024-02-09T12:00:00Z"),
            row(2, "2024-02-09T13:00:00Z"),
            row(1, "2024-02-10T13:00:00Z"),
        ]
        .concat();
        assert_eq!(record_interval_h(&read(&text).unwrap()), Some(24.0));
        let one = format!("{HEAD}{}", row(1, "2024-02-08T12:00:00Z"));
        assert_eq!(record_interval_h(&read(&one).unwrap()), None);
    }

    #[test]
    fn bad_cells_name_file_line_and_column() {
        let ok = format!(
            "{HEAD}1,2024-02-08T00:00:00Z,5.5,80.0,12.0,12.0,190,32,32000,bulk_carrier,1.1\n"
        );
        assert_eq!(read(&ok).unwrap().len(), 1);
        let e = read(&format!(
            "{HEAD}1,2024-02-08T00:00:00Z,5.5,80.0,twelve,12.0,190,32,32000,bulk_carrier,1.1\n"
        ))
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "mine.csv: line 2, column `distance_nm`: `twelve` is not a number"
        );
        let e = read(&format!(
            "{HEAD}1,2024-02-08T00:00:00Z,5.5,80.0,12,12.0,190,32,32000,bulk_carrier,NaN\n"
        ))
        .unwrap_err();
        assert!(
            e.to_string().contains("line 2, column `fcr_mt_per_h`"),
            "{e}"
        );
        let e = read("vessel_id,timestamp\n1,2024-02-08T00:00:00Z\n").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("mine.csv: line 1: missing column(s) lat, lon"),
            "{e}"
        );
        assert!(matches!(read("").unwrap_err(), RecordsError::Empty { .. }));
        assert!(matches!(
            read(HEAD).unwrap_err(),
            RecordsError::Empty { .. }
        ));
        let e = read(&format!(
            "{HEAD}1,2024-02-08T00:00:00Z,5.5,80.0,12,12.0,190,32,32000,yacht,1.1\n"
        ))
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("column `ship_type`: `yacht` is not one of"),
            "{e}"
        );
        // Values no ship has, and one too large for the f32 features.
        for (row, want) in [
            (
                "5.5,80.0,-3,12.0,190,32,32000",
                "column `distance_nm`: negative distance -3",
            ),
            (
                "5.5,80.0,12,-1,190,32,32000",
                "column `sog_kn`: negative speed -1",
            ),
            (
                "5.5,80.0,12,12.0,0,32,32000",
                "column `loa_m`: 0: a ship's size must be positive",
            ),
            (
                "5.5,80.0,12,12.0,190,32,1e300",
                "column `gt`: `1e300` is out of range",
            ),
        ] {
            let e = read(&format!(
                "{HEAD}1,2024-02-08T00:00:00Z,{row},bulk_carrier,1.1\n"
            ))
            .unwrap_err();
            assert!(e.to_string().contains(&format!("line 2, {want}")), "{e}");
        }
    }
}
