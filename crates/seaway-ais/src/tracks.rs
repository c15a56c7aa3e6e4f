//! Tracks as Parquet: one row per resampled point, with the vessel's static data repeated on
//! each row, so DuckDB, Polars, Spark or pandas read it with no seaway code.
//!
//! | column | type | meaning |
//! |---|---|---|
//! | `track_id` | INT64 | track number, unique within the file, from 1 |
//! | `mmsi` | INT64 | Maritime Mobile Service Identity |
//! | `time` | INT64 TIMESTAMP(MILLIS, UTC) | resampled time |
//! | `lat_deg`, `lon_deg` | DOUBLE | WGS 84 position, decimal degrees |
//! | `sog_kn` | DOUBLE | speed over ground, knots |
//! | `cog_deg` | DOUBLE | course over ground, compass degrees [0, 360) |
//! | `heading_deg` | DOUBLE, nullable | true heading, compass degrees |
//! | `ship_type` | INT32, nullable | AIS ship-and-cargo type code (ITU-R M.1371 table 53) |
//! | `ship_class` | UTF8 | `cargo`, `tanker`, `passenger`, `fishing`, `tug`, `pleasure`, `high_speed`, `service`, `other`, `unknown` |
//! | `length_m`, `beam_m`, `draught_m` | DOUBLE, nullable | dimensions, metres |
//! | `name` | UTF8, nullable | vessel name |
//! | `imo` | INT64, nullable | IMO number |
//!
//! File metadata (key–value): `seaway.schema` = `tracks/1`, `seaway.interval_s`, `seaway.source`.

use parquet::basic::Compression;
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int32Type, Int64Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::{SerializedColumnWriter, SerializedFileWriter};
use parquet::record::Field;
use parquet::schema::parser::parse_message_type;
use seaway_core::io::AtomicFile;
use seaway_core::track::{ShipClass, Track, TrackPoint, VesselStatic};
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub const SCHEMA_TAG: &str = "tracks/1";

const SCHEMA: &str = "
message seaway_track_point {
  REQUIRED INT64 track_id;
  REQUIRED INT64 mmsi;
  REQUIRED INT64 time (TIMESTAMP(MILLIS,true));
  REQUIRED DOUBLE lat_deg;
  REQUIRED DOUBLE lon_deg;
  REQUIRED DOUBLE sog_kn;
  REQUIRED DOUBLE cog_deg;
  OPTIONAL DOUBLE heading_deg;
  OPTIONAL INT32 ship_type;
  REQUIRED BYTE_ARRAY ship_class (UTF8);
  OPTIONAL DOUBLE length_m;
  OPTIONAL DOUBLE beam_m;
  OPTIONAL DOUBLE draught_m;
  OPTIONAL BYTE_ARRAY name (UTF8);
  OPTIONAL INT64 imo;
}";

#[derive(Debug, thiserror::Error)]
pub enum TracksError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a readable Parquet file: {source}")]
    Parquet {
        path: PathBuf,
        source: parquet::errors::ParquetError,
    },
    #[error("{path}: row {row}: {msg}")]
    Row {
        path: PathBuf,
        row: usize,
        msg: String,
    },
}

/// File-level facts stored beside the rows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TracksMeta {
    pub interval_s: Option<f64>,
    pub source: Option<String>,
    /// Further `seaway.*` entries: `seaway.config` (the resolved config, JSON) and
    /// `seaway.summary` (the import or generator summary, JSON).
    pub extra: std::collections::BTreeMap<String, String>,
}

const ROW_GROUP: usize = 1 << 20;

/// Writes tracks atomically (temporary file, then rename).
pub fn write_tracks(path: &Path, tracks: &[Track], meta: &TracksMeta) -> Result<(), TracksError> {
    let io = |source| TracksError::Io {
        path: path.to_path_buf(),
        source,
    };
    let pq = |source| TracksError::Parquet {
        path: path.to_path_buf(),
        source,
    };
    let schema = Arc::new(parse_message_type(SCHEMA).expect("valid schema"));
    let mut kv = vec![KeyValue::new(
        "seaway.schema".into(),
        SCHEMA_TAG.to_string(),
    )];
    if let Some(i) = meta.interval_s {
        kv.push(KeyValue::new("seaway.interval_s".into(), format!("{i}")));
    }
    if let Some(s) = &meta.source {
        kv.push(KeyValue::new("seaway.source".into(), s.clone()));
    }
    for (k, v) in &meta.extra {
        kv.push(KeyValue::new(k.clone(), v.clone()));
    }
    let props = Arc::new(
        WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_key_value_metadata(Some(kv))
            .build(),
    );
    let mut out = AtomicFile::create(path).map_err(io)?;
    {
        let mut w = SerializedFileWriter::new(out.writer(), schema, props).map_err(pq)?;
        let rows: Vec<(&Track, &TrackPoint)> = tracks
            .iter()
            .flat_map(|t| t.points.iter().map(move |p| (t, p)))
            .collect();
        for chunk in rows.chunks(ROW_GROUP) {
            write_group(&mut w, chunk).map_err(pq)?;
        }
        if rows.is_empty() {
            write_group(&mut w, &[]).map_err(pq)?;
        }
        w.close().map_err(pq)?;
    }
    out.commit().map_err(io)
}

fn write_group<W: std::io::Write + Send>(
    w: &mut SerializedFileWriter<W>,
    rows: &[(&Track, &TrackPoint)],
) -> parquet::errors::Result<()> {
    let mut rg = w.next_row_group()?;
    let mut col = 0;
    while let Some(mut c) = rg.next_column()? {
        write_column(&mut c, col, rows)?;
        c.close()?;
        col += 1;
    }
    rg.close()?;
    Ok(())
}

// Optional columns: values for present rows, definition level 1/0 per row.
fn opt<T: Copy>(
    rows: &[(&Track, &TrackPoint)],
    f: impl Fn(&Track, &TrackPoint) -> Option<T>,
) -> (Vec<T>, Vec<i16>) {
    let mut vals = Vec::new();
    let defs = rows
        .iter()
        .map(|(t, p)| match f(t, p) {
            Some(v) => {
                vals.push(v);
                1
            }
            None => 0,
        })
        .collect();
    (vals, defs)
}

/// Column `col` of the tracks schema for `rows`.
fn write_column(
    c: &mut SerializedColumnWriter<'_>,
    col: usize,
    rows: &[(&Track, &TrackPoint)],
) -> parquet::errors::Result<()> {
    let req_i64 = |f: &dyn Fn(&Track, &TrackPoint) -> i64| {
        rows.iter().map(|(t, p)| f(t, p)).collect::<Vec<i64>>()
    };
    let req_f64 =
        |f: &dyn Fn(&TrackPoint) -> f64| rows.iter().map(|(_, p)| f(p)).collect::<Vec<f64>>();
    match col {
        0 => c
            .typed::<Int64Type>()
            .write_batch(&req_i64(&|t, _| t.track_id as i64), None, None)
            .map(|_| ())?,
        1 => c
            .typed::<Int64Type>()
            .write_batch(&req_i64(&|t, _| i64::from(t.mmsi)), None, None)
            .map(|_| ())?,
        2 => c
            .typed::<Int64Type>()
            .write_batch(&req_i64(&|_, p| p.time_ms), None, None)
            .map(|_| ())?,
        3 => c
            .typed::<DoubleType>()
            .write_batch(&req_f64(&|p| p.lat_deg), None, None)
            .map(|_| ())?,
        4 => c
            .typed::<DoubleType>()
            .write_batch(&req_f64(&|p| p.lon_deg), None, None)
            .map(|_| ())?,
        5 => c
            .typed::<DoubleType>()
            .write_batch(&req_f64(&|p| p.sog_kn), None, None)
            .map(|_| ())?,
        6 => c
            .typed::<DoubleType>()
            .write_batch(&req_f64(&|p| p.cog_deg), None, None)
            .map(|_| ())?,
        7 => {
            let (v, d) = opt(rows, |_, p| p.heading_deg);
            c.typed::<DoubleType>()
                .write_batch(&v, Some(&d), None)
                .map(|_| ())?
        }
        8 => {
            let (v, d) = opt(rows, |t, _| t.vessel.ship_type.map(|x| x as i32));
            c.typed::<Int32Type>()
                .write_batch(&v, Some(&d), None)
                .map(|_| ())?
        }
        9 => {
            let v: Vec<ByteArray> = rows
                .iter()
                .map(|(t, _)| ByteArray::from(t.vessel.ship_class().name()))
                .collect();
            c.typed::<ByteArrayType>()
                .write_batch(&v, None, None)
                .map(|_| ())?
        }
        10..=12 => {
            let (v, d) = opt(rows, |t, _| match col {
                10 => t.vessel.length_m,
                11 => t.vessel.beam_m,
                _ => t.vessel.draught_m,
            });
            c.typed::<DoubleType>()
                .write_batch(&v, Some(&d), None)
                .map(|_| ())?
        }
        13 => {
            let mut vals = Vec::new();
            let defs: Vec<i16> = rows
                .iter()
                .map(|(t, _)| match &t.vessel.name {
                    Some(n) => {
                        vals.push(ByteArray::from(n.as_str()));
                        1
                    }
                    None => 0,
                })
                .collect();
            c.typed::<ByteArrayType>()
                .write_batch(&vals, Some(&defs), None)
                .map(|_| ())?
        }
        14 => {
            let (v, d) = opt(rows, |t, _| t.vessel.imo.map(i64::from));
            c.typed::<Int64Type>()
                .write_batch(&v, Some(&d), None)
                .map(|_| ())?
        }
        _ => unreachable!("schema has 15 columns"),
    }
    Ok(())
}

/// Reads tracks written by [`write_tracks`] (or by any tool that kept its column names).
pub fn read_tracks(path: &Path) -> Result<(Vec<Track>, TracksMeta), TracksError> {
    let file = std::fs::File::open(path).map_err(|source| TracksError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let pq = |source| TracksError::Parquet {
        path: path.to_path_buf(),
        source,
    };
    let reader = SerializedFileReader::new(file).map_err(pq)?;
    let meta = tracks_meta(&reader);
    let mut tracks: Vec<Track> = Vec::new();
    for (row_no, row) in reader.get_row_iter(None).map_err(pq)?.enumerate() {
        let row = row.map_err(pq)?;
        let bad = |msg: String| TracksError::Row {
            path: path.to_path_buf(),
            row: row_no + 1,
            msg,
        };
        let TrackRow {
            track_id,
            mmsi,
            point,
            vessel,
        } = track_row(&row, &bad)?;
        let id = track_id.ok_or_else(|| bad("column `track_id` missing or null".into()))? as u64;
        match tracks.last_mut() {
            Some(t) if t.track_id == id => t.points.push(point),
            _ => tracks.push(Track {
                track_id: id,
                mmsi: mmsi.ok_or_else(|| bad("column `mmsi` missing or null".into()))? as u32,
                vessel,
                points: vec![point],
            }),
        }
    }
    Ok((tracks, meta))
}

/// The file's `seaway.*` metadata.
fn tracks_meta(reader: &SerializedFileReader<std::fs::File>) -> TracksMeta {
    let mut meta = TracksMeta::default();
    if let Some(kv) = reader.metadata().file_metadata().key_value_metadata() {
        for e in kv {
            match (e.key.as_str(), &e.value) {
                ("seaway.interval_s", Some(v)) => meta.interval_s = v.parse().ok(),
                ("seaway.source", Some(v)) => meta.source = Some(v.clone()),
                ("seaway.schema", _) => {}
                (k, Some(v)) if k.starts_with("seaway.") => {
                    meta.extra.insert(k.to_string(), v.clone());
                }
                _ => {}
            }
        }
    }
    meta
}

/// One row's point, its vessel's static data, and the ids that place it in a track.
struct TrackRow {
    track_id: Option<i64>,
    mmsi: Option<i64>,
    point: TrackPoint,
    vessel: VesselStatic,
}

/// One Parquet row as a track point, by column name; `bad` names the row in errors.
fn track_row(
    row: &parquet::record::Row,
    bad: &dyn Fn(String) -> TracksError,
) -> Result<TrackRow, TracksError> {
    let mut track_id = None;
    let mut mmsi = None;
    let mut time = None;
    let (mut lat, mut lon, mut sog, mut cog) = (None, None, None, None);
    let mut st = VesselStatic::default();
    let mut heading = None;
    let mut class = None;
    for (name, f) in row.get_column_iter() {
        let as_i64 = match f {
            Field::Long(v) | Field::TimestampMillis(v) => Some(*v),
            Field::Int(v) => Some(i64::from(*v)),
            Field::TimestampMicros(v) => Some(*v / 1000),
            _ => None,
        };
        let as_f64 = match f {
            Field::Double(v) => Some(*v),
            Field::Float(v) => Some(f64::from(*v)),
            _ => as_i64.map(|v| v as f64),
        };
        match name.as_str() {
            "track_id" => track_id = as_i64,
            "mmsi" => mmsi = as_i64,
            "time" => time = as_i64,
            "lat_deg" => lat = as_f64,
            "lon_deg" => lon = as_f64,
            "sog_kn" => sog = as_f64,
            "cog_deg" => cog = as_f64,
            "heading_deg" => heading = as_f64,
            "ship_type" => st.ship_type = as_i64.map(|v| v as u32),
            "length_m" => st.length_m = as_f64,
            "beam_m" => st.beam_m = as_f64,
            "draught_m" => st.draught_m = as_f64,
            "imo" => st.imo = as_i64.map(|v| v as u32),
            "name" => {
                st.name = if let Field::Str(s) = f {
                    Some(s.clone())
                } else {
                    None
                }
            }
            "ship_class" => {
                class = if let Field::Str(s) = f {
                    ShipClass::from_name(s)
                } else {
                    None
                }
            }
            _ => {}
        }
    }
    let need =
        |v: Option<f64>, n: &str| v.ok_or_else(|| bad(format!("column `{n}` missing or null")));
    let point = TrackPoint {
        time_ms: time.ok_or_else(|| bad("column `time` missing or null".into()))?,
        lat_deg: need(lat, "lat_deg")?,
        lon_deg: need(lon, "lon_deg")?,
        sog_kn: need(sog, "sog_kn")?,
        cog_deg: need(cog, "cog_deg")?,
        heading_deg: heading,
    };
    if st.ship_type.is_none() {
        st.ship_type = class
            .filter(|c| *c != ShipClass::Unknown)
            .map(|c| c.ais_code());
    }
    Ok(TrackRow {
        track_id,
        mmsi,
        point,
        vessel: st,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let t = Track {
            track_id: 7,
            mmsi: 219_000_001,
            vessel: VesselStatic {
                name: Some("TEST".into()),
                ship_type: Some(70),
                length_m: Some(120.0),
                ..Default::default()
            },
            points: vec![
                TrackPoint {
                    time_ms: 1_700_000_000_000,
                    lat_deg: 5.5,
                    lon_deg: 80.5,
                    sog_kn: 12.0,
                    cog_deg: 90.0,
                    heading_deg: Some(91.0),
                },
                TrackPoint {
                    time_ms: 1_700_000_600_000,
                    lat_deg: 5.5,
                    lon_deg: 80.53,
                    sog_kn: 12.1,
                    cog_deg: 90.5,
                    heading_deg: None,
                },
            ],
        };
        let u = Track {
            track_id: 8,
            mmsi: 1,
            vessel: VesselStatic::default(),
            points: vec![t.points[0]],
        };
        let dir = std::env::temp_dir().join(format!("seaway-tracks-{}", std::process::id()));
        let path = dir.join("t.parquet");
        let mut meta = TracksMeta {
            interval_s: Some(600.0),
            source: Some("test".into()),
            ..Default::default()
        };
        meta.extra
            .insert("seaway.config".into(), "{\"a\":1}".into());
        write_tracks(&path, &[t.clone(), u.clone()], &meta).unwrap();
        let (back, m) = read_tracks(&path).unwrap();
        assert_eq!(back, vec![t, u]);
        assert_eq!(m, meta);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn garbage_is_a_named_error() {
        let dir = std::env::temp_dir().join(format!("seaway-tracks-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.parquet");
        std::fs::write(&path, b"not parquet at all").unwrap();
        let e = read_tracks(&path).unwrap_err().to_string();
        assert!(e.contains("bad.parquet") && e.contains("Parquet"), "{e}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
