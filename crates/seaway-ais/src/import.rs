//! The import pipeline: files and directories (NMEA or CSV, optionally gzipped) in, cleaned
//! tracks and a summary out. Input is streamed line by line; only the distinct fixes kept for
//! tracks stay in memory.

use crate::clean::{CleanConfig, CleanStats, RawFix, TrackBuilder, NO_TIMESTAMP};
use crate::csv_input::{read_csv, ColumnMap};
use crate::message::{AisMessage, PositionExtra};
use crate::nmea::{DecodeStats, NmeaDecoder};
use seaway_core::geo::{BBox, LatLon};
use seaway_core::time::{format_utc, UnixMs};
use seaway_core::track::Track;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("{path}: {source}")]
    Input {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: no input files found (looked for .nmea, .aivdm, .ais, .txt, .log, .csv, optionally .gz)")]
    Empty { path: PathBuf },
}

/// Everything that decides an import's result; written into the output with the summary.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ImportConfig {
    pub clean: CleanConfig,
    /// Column map for CSV inputs whose headers the known schemas do not cover.
    pub columns: ColumnMap,
    /// Multi-fragment messages not completed within this many lines are dropped as stale.
    pub max_fragment_age_lines: u64,
    /// For NMEA logs without receive times (no tag blocks, no `$PGHP`): the time given to
    /// their messages. Without it such positions are rejected as `no_timestamp`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub untimed: Option<UntimedClock>,
}

/// Receive times for a log that has none: its first message at `start_ms`, each later one
/// `interval_ms` after the one before (every file of the import continues the count).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct UntimedClock {
    pub start_ms: UnixMs,
    pub interval_ms: i64,
}

impl ImportConfig {
    pub fn new(clean: CleanConfig, columns: ColumnMap) -> Self {
        Self {
            clean,
            columns,
            max_fragment_age_lines: 50,
            untimed: None,
        }
    }
}

/// One input file as read.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FileSummary {
    pub path: String,
    /// `nmea`, `marinecadastre`, `dma` or `mapped` (CSV through a column map).
    pub format: String,
    pub lines: u64,
    /// Set when the file could not be read to its end (truncated gzip, unmapped CSV header…).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The import summary; `--json` prints it as is. Key names are a stable interface.
#[derive(Debug, Clone, Serialize, Deserialize, Default, PartialEq)]
pub struct ImportSummary {
    /// NMEA lines plus CSV data rows read.
    pub lines: u64,
    /// VDM/VDO sentences with a valid checksum.
    pub sentences: u64,
    pub sentences_by_talker: BTreeMap<String, u64>,
    /// Decoded messages by message type.
    pub messages: BTreeMap<String, u64>,
    /// Lines, rows and fixes dropped, by reason.
    pub rejected: BTreeMap<String, u64>,
    /// Position fixes handed to cleaning, and kept in tracks.
    pub fixes: u64,
    pub fixes_kept: u64,
    /// Vessels with at least one track.
    pub vessels: u64,
    pub tracks: u64,
    pub points: u64,
    pub time_start: Option<String>,
    pub time_end: Option<String>,
    /// [lat_min, lat_max, lon_min, lon_max] of the resampled points, degrees.
    pub bbox_deg: Option<[f64; 4]>,
    pub files: Vec<FileSummary>,
}

impl ImportSummary {
    /// Fills the track-derived fields (vessels, tracks, points, time span, box).
    pub fn describe_tracks(&mut self, tracks: &[Track]) {
        let mut vessels: Vec<u32> = tracks.iter().map(|t| t.mmsi).collect();
        vessels.sort_unstable();
        vessels.dedup();
        self.vessels = vessels.len() as u64;
        self.tracks = tracks.len() as u64;
        self.points = tracks.iter().map(|t| t.points.len() as u64).sum();
        let mut bbox = BBox::empty();
        let (mut t0, mut t1) = (i64::MAX, i64::MIN);
        for p in tracks.iter().flat_map(|t| &t.points) {
            bbox.extend(LatLon::new(p.lat_deg, p.lon_deg));
            t0 = t0.min(p.time_ms);
            t1 = t1.max(p.time_ms);
        }
        if !bbox.is_empty() {
            self.bbox_deg = Some([
                bbox.lat_min_deg,
                bbox.lat_max_deg,
                bbox.lon_min_deg,
                bbox.lon_max_deg,
            ]);
            self.time_start = Some(format_utc(t0));
            self.time_end = Some(format_utc(t1));
        }
    }

    /// A human-readable report, one fact a line.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let map = |m: &BTreeMap<String, u64>| {
            if m.is_empty() {
                "none".to_string()
            } else {
                m.iter()
                    .map(|(k, v)| format!("{k}: {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        };
        // Generated tracks have nothing read or rejected: leave those lines out.
        if self.lines > 0 || self.fixes > 0 {
            let _ = writeln!(s, "lines read        {}", self.lines);
            let _ = writeln!(
                s,
                "sentences         {} ({})",
                self.sentences,
                map(&self.sentences_by_talker)
            );
            // Message types in numeric order (the JSON object keys sort as text).
            let mut types: Vec<(u32, u64)> = self
                .messages
                .iter()
                .filter_map(|(k, v)| Some((k.parse().ok()?, *v)))
                .collect();
            types.sort_unstable();
            let types = types
                .iter()
                .map(|(k, v)| format!("{k}: {v}"))
                .collect::<Vec<_>>()
                .join(", ");
            let _ = writeln!(
                s,
                "messages by type  {}",
                if types.is_empty() {
                    "none".into()
                } else {
                    types
                }
            );
            let _ = writeln!(s, "rejected          {}", map(&self.rejected));
            let _ = writeln!(
                s,
                "fixes             {} in, {} kept in tracks",
                self.fixes, self.fixes_kept
            );
        }
        let _ = writeln!(s, "vessels           {}", self.vessels);
        let _ = writeln!(s, "tracks            {}", self.tracks);
        let _ = writeln!(s, "points            {}", self.points);
        if let (Some(a), Some(b)) = (&self.time_start, &self.time_end) {
            let _ = writeln!(s, "time span         {a} .. {b}");
        }
        if let Some([a, b, c, d]) = self.bbox_deg {
            let _ = writeln!(
                s,
                "bounding box      lat {a:.4}..{b:.4}, lon {c:.4}..{d:.4}"
            );
        }
        for f in self.files.iter().filter(|f| f.error.is_some()) {
            let _ = writeln!(
                s,
                "warning           {}: {}",
                f.path,
                f.error.as_deref().unwrap_or("")
            );
        }
        s
    }
}

const EXTENSIONS: [&str; 6] = ["nmea", "aivdm", "ais", "txt", "log", "csv"];

fn wanted(p: &Path) -> bool {
    let name = p
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let name = name.strip_suffix(".gz").unwrap_or(&name);
    EXTENSIONS.iter().any(|e| name.ends_with(&format!(".{e}")))
}

/// Expands directories (recursively, sorted) into input files; files named directly are kept
/// whatever their extension. Missing paths are an error naming them.
pub fn expand_inputs(paths: &[PathBuf]) -> Result<Vec<PathBuf>, ImportError> {
    let mut out = Vec::new();
    for p in paths {
        let md = std::fs::metadata(p).map_err(|source| ImportError::Input {
            path: p.clone(),
            source,
        })?;
        if md.is_dir() {
            let before = out.len();
            walk(p, &mut out)?;
            if out.len() == before {
                return Err(ImportError::Empty { path: p.clone() });
            }
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), ImportError> {
    let err = |source| ImportError::Input {
        path: dir.to_path_buf(),
        source,
    };
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(err)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for e in entries {
        if e.is_dir() {
            walk(&e, out)?;
        } else if wanted(&e) {
            out.push(e);
        }
    }
    Ok(())
}

/// Opens a file, transparently gunzipping `.gz` (or anything starting with the gzip magic).
pub fn open_input(path: &Path) -> Result<Box<dyn BufRead + Send>, ImportError> {
    let err = |source| ImportError::Input {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(err)?;
    let mut r = BufReader::with_capacity(1 << 16, file);
    let magic = r.fill_buf().map_err(err)?;
    if magic.len() >= 2 && magic[0] == 0x1f && magic[1] == 0x8b {
        Ok(Box::new(BufReader::with_capacity(
            1 << 16,
            flate2::bufread::MultiGzDecoder::new(r),
        )))
    } else {
        Ok(Box::new(r))
    }
}

/// Runs the import; returns the tracks and the summary. Bad lines, rows and truncated files
/// are counted and skipped; only a missing or unreadable input stops the import.
pub fn import(
    paths: &[PathBuf],
    cfg: &ImportConfig,
) -> Result<(Vec<Track>, ImportSummary), ImportError> {
    let files = expand_inputs(paths)?;
    let mut builder = TrackBuilder::new(cfg.clean.clone());
    let mut decode_stats = DecodeStats::default();
    let mut summary = ImportSummary::default();
    let mut csv_rejected: BTreeMap<String, u64> = BTreeMap::new();
    let mut csv_rows = 0u64;
    // Messages given a time by the untimed clock so far.
    let mut untimed = cfg.untimed.map(|c| (c, 0i64));
    for path in &files {
        let mut reader = open_input(path)?;
        let head = reader.fill_buf().map_err(|source| ImportError::Input {
            path: path.clone(),
            source,
        });
        let is_nmea = match head {
            Ok(h) => looks_like_nmea(h),
            Err(e) => {
                // A gzip stream broken in its first block reads as an error here.
                summary.files.push(FileSummary {
                    path: path.display().to_string(),
                    format: "unknown".into(),
                    lines: 0,
                    error: Some(e.to_string()),
                });
                *csv_rejected.entry("truncated_input".into()).or_default() += 1;
                continue;
            }
        };
        if is_nmea {
            let mut dec = NmeaDecoder::new();
            dec.max_fragment_age_lines = cfg.max_fragment_age_lines;
            let err = feed_nmea(&mut reader, &mut dec, &mut builder, &mut untimed);
            let stats = dec.finish();
            summary.files.push(FileSummary {
                path: path.display().to_string(),
                format: "nmea".into(),
                lines: stats.lines,
                error: err.clone(),
            });
            if err.is_some() {
                *csv_rejected.entry("truncated_input".into()).or_default() += 1;
            }
            decode_stats.merge(&stats);
        } else {
            let mut statics = Vec::new();
            let res = read_csv(
                &mut reader,
                &cfg.columns,
                |f| builder.push(f),
                |m, s| statics.push((m, s)),
            );
            for (m, s) in &statics {
                builder.push_static(*m, s);
            }
            match res {
                Ok(out) => {
                    csv_rows += out.rows;
                    for (k, v) in out.rejected {
                        *csv_rejected.entry(k.to_string()).or_default() += v;
                    }
                    let truncated = out.io_error.clone();
                    if truncated.is_some() {
                        *csv_rejected.entry("truncated_input".into()).or_default() += 1;
                    }
                    summary.files.push(FileSummary {
                        path: path.display().to_string(),
                        format: out.schema.into(),
                        lines: out.rows,
                        error: truncated,
                    });
                }
                Err(msg) => {
                    *csv_rejected.entry("csv_unmapped_file".into()).or_default() += 1;
                    summary.files.push(FileSummary {
                        path: path.display().to_string(),
                        format: "csv".into(),
                        lines: 0,
                        error: Some(msg),
                    });
                }
            }
        }
    }
    let (tracks, clean): (Vec<Track>, CleanStats) = builder.finish();
    let d = decode_stats.summary();
    summary.lines = d.lines + csv_rows;
    summary.sentences = d.sentences;
    summary.sentences_by_talker = d.sentences_by_talker;
    summary.messages = d.messages;
    summary.rejected = d.rejected;
    for (k, v) in csv_rejected.into_iter().chain(clean.rejected) {
        *summary.rejected.entry(k).or_default() += v;
    }
    summary.fixes = clean.fixes_in;
    summary.fixes_kept = clean.fixes_kept;
    summary.describe_tracks(&tracks);
    Ok((tracks, summary))
}

fn looks_like_nmea(head: &[u8]) -> bool {
    head.split(|&c| c == b'\n')
        .map(|l| l.trim_ascii())
        .find(|l| !l.is_empty() && l[0] != b'#')
        .is_some_and(|l| matches!(l[0], b'!' | b'$' | b'\\'))
}

/// Streams NMEA lines into the decoder and the track builder. Returns the I/O error that
/// ended the file early, if any (the lines before it are kept).
fn feed_nmea(
    reader: &mut dyn BufRead,
    dec: &mut NmeaDecoder,
    builder: &mut TrackBuilder,
    untimed: &mut Option<(UntimedClock, i64)>,
) -> Option<String> {
    let mut line = Vec::with_capacity(256);
    loop {
        line.clear();
        match reader.read_until(b'\n', &mut line) {
            Ok(0) => return None,
            Ok(_) => {}
            Err(e) => return Some(format!("input ends early: {e}")),
        }
        let Some(d) = dec.feed_line(&line) else {
            continue;
        };
        // A message without a receive time of its own takes the untimed clock's next tick.
        let time_ms = d.time_ms.or_else(|| {
            untimed.as_mut().map(|(c, n)| {
                *n += 1;
                c.start_ms + (*n - 1) * c.interval_ms
            })
        });
        match &d.message {
            AisMessage::Position(p) if p.is_vessel() => {
                let Some(t) = time_ms else {
                    builder.reject(NO_TIMESTAMP);
                    continue;
                };
                builder.push(RawFix::new(
                    p.header.mmsi,
                    t,
                    p.lat_deg,
                    p.lon_deg,
                    p.sog_kn(),
                    p.cog_deg(),
                    p.heading(),
                    p.status,
                ));
                if let PositionExtra::ClassBExtended { statics, .. } = &p.extra {
                    builder.push_static(p.header.mmsi, &statics.vessel());
                }
            }
            AisMessage::Static { header, report } => {
                builder.push_static(header.mmsi, &report.vessel())
            }
            _ => {}
        }
    }
}
