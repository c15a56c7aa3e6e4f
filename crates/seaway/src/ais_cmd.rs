//! `seaway ais …`

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use seaway_ais::bench::bench_decode_and_json;
use seaway_ais::clean::CleanConfig;
use seaway_ais::csv_input::ColumnMap;
use seaway_ais::gpsd::write_json;
use seaway_ais::import::{
    expand_inputs, import, open_input, ImportConfig, ImportSummary, UntimedClock,
};
use seaway_ais::synth::{generate, SynthConfig};
use seaway_ais::tracks::{read_tracks, write_tracks, TracksMeta};
use seaway_ais::NmeaDecoder;
use seaway_core::time::{parse_duration_ms, parse_utc_ms};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum AisCommand {
    /// Import NMEA (AIVDM/AIVDO) and CSV files or directories into cleaned, resampled tracks (Parquet).
    Import(ImportArgs),
    /// Summarise a tracks file: what its import read and rejected, vessels, tracks, points, span, box.
    Stats(StatsArgs),
    /// Decode NMEA files to JSON lines on standard output, with gpsd's field names and units.
    Decode(DecodeArgs),
    /// Generate the embedded default traffic of the default region as tracks (Parquet).
    Synth(SynthArgs),
    /// Benchmark: decoding sentences per second on one core.
    Bench(BenchArgs),
}

#[derive(Args)]
pub struct ImportArgs {
    /// Input files or directories (searched recursively for .nmea, .aivdm, .ais, .txt, .log, .csv, and .gz of them).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output Parquet file (written atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// Resampling interval, e.g. 10m, 1m, 30s.
    #[arg(long, default_value = "10m")]
    pub interval: String,
    /// Split a vessel's track where reports are further apart than this.
    #[arg(long, default_value = "30m")]
    pub gap: String,
    /// Drop fixes implying more than this speed (knots) from their neighbours.
    #[arg(long, default_value_t = 50.0)]
    pub max_speed: f64,
    /// A stop (SOG < 0.5 kn, moored or at anchor) lasting this long is a port stay: dropped, track split.
    #[arg(long, default_value = "30m")]
    pub port_stay: String,
    /// Drop tracks with fewer resampled points than this.
    #[arg(long, default_value_t = 2)]
    pub min_points: usize,
    /// CSV column map for other schemas: FIELD=COLUMN,… with fields time, mmsi, lat, lon, sog, cog,
    /// heading, status, name, ship_type, length, beam, draught, imo, callsign.
    #[arg(long)]
    pub columns: Option<String>,
    /// The same column map as a TOML file of `field = "column"` lines.
    #[arg(long)]
    pub columns_file: Option<PathBuf>,
    /// For NMEA logs whose sentences carry no receive time (no NMEA 4 tag block, no `$PGHP`):
    /// the UTC time of the log's first message (ISO 8601), each later one --untimed-interval
    /// after it. Without it their positions are rejected as `no_timestamp`.
    #[arg(long, value_name = "TIME")]
    pub untimed_start: Option<String>,
    /// The time between consecutive untimed messages (with --untimed-start).
    #[arg(long, default_value = "1s", requires = "untimed_start")]
    pub untimed_interval: String,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct StatsArgs {
    /// A tracks Parquet file.
    pub file: PathBuf,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct DecodeArgs {
    /// NMEA files (plain or .gz).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Do not print the summary to standard error.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Args)]
pub struct SynthArgs {
    /// Region: `default` (the sea south of Sri Lanka, 2–10°N 76–88°E).
    #[arg(long, default_value = "default")]
    pub region: String,
    /// Start time (UTC, ISO 8601).
    #[arg(long, default_value = "2024-02-08T00:00:00Z")]
    pub start: String,
    /// Length of the window in hours.
    #[arg(long, default_value_t = 24.0)]
    pub hours: f64,
    /// Vessels present at any time.
    #[arg(long, default_value_t = 300)]
    pub vessels: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Interval between track points.
    #[arg(long, default_value = "10m")]
    pub interval: String,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct BenchArgs {
    /// An NMEA file, decoded from memory over and over.
    pub file: PathBuf,
    /// Minimum measuring time in seconds.
    #[arg(long, default_value_t = 3.0)]
    pub seconds: f64,
    #[arg(long)]
    pub json: bool,
}

pub fn run(c: AisCommand) -> Result<()> {
    match c {
        AisCommand::Import(a) => run_import(a).map(|_| ()),
        AisCommand::Stats(a) => run_stats(a),
        AisCommand::Decode(a) => run_decode(a),
        AisCommand::Synth(a) => run_synth(a).map(|_| ()),
        AisCommand::Bench(a) => run_bench(a),
    }
}

fn duration(flag: &str, v: &str) -> Result<i64> {
    parse_duration_ms(v).map_err(|e| anyhow::anyhow!("--{flag}: {e}"))
}

pub fn import_config(a: &ImportArgs) -> Result<ImportConfig> {
    let mut columns = ColumnMap::default();
    if let Some(f) = &a.columns_file {
        let text = std::fs::read_to_string(f)
            .with_context(|| format!("cannot read --columns-file {}", f.display()))?;
        columns =
            ColumnMap::from_toml(&text).map_err(|e| anyhow::anyhow!("{}: {e}", f.display()))?;
    }
    if let Some(s) = &a.columns {
        let extra = ColumnMap::parse_pairs(s).map_err(|e| anyhow::anyhow!("--columns: {e}"))?;
        // Flags override the file, field by field.
        let mut merged = serde_json::to_value(&columns)?;
        for (k, v) in serde_json::to_value(&extra)?.as_object().unwrap() {
            if !v.is_null() {
                merged[k] = v.clone();
            }
        }
        columns = serde_json::from_value(merged)?;
    }
    if !(a.max_speed > 0.0) {
        bail!("--max-speed must be positive");
    }
    let clean = CleanConfig {
        interval_ms: duration("interval", &a.interval)?,
        gap_ms: duration("gap", &a.gap)?,
        max_speed_kn: a.max_speed,
        port_stay_ms: duration("port-stay", &a.port_stay)?,
        min_points: a.min_points,
        ..CleanConfig::default()
    };
    let mut cfg = ImportConfig::new(clean, columns);
    if let Some(t) = &a.untimed_start {
        let start_ms = parse_utc_ms(t)
            .with_context(|| format!("--untimed-start: `{t}` is not an ISO 8601 UTC time"))?;
        let interval_ms = duration("untimed-interval", &a.untimed_interval)?;
        if interval_ms <= 0 {
            bail!("--untimed-interval must be positive");
        }
        cfg.untimed = Some(UntimedClock {
            start_ms,
            interval_ms,
        });
    }
    Ok(cfg)
}

/// Runs an import and writes the tracks, with the resolved config and the summary stored in the
/// file's metadata (`seaway.config`, `seaway.summary`).
pub fn run_import(a: ImportArgs) -> Result<ImportSummary> {
    let cfg = import_config(&a)?;
    let (tracks, summary) = import(&a.inputs, &cfg)?;
    // Not one position read (unreadable or unmapped files, or no position reports in them):
    // an empty tracks file would hide that, so nothing is written.
    if summary.fixes == 0 {
        let errors: Vec<String> = summary
            .files
            .iter()
            .filter_map(|f| f.error.as_ref().map(|e| format!("{}: {e}", f.path)))
            .collect();
        let untimed = summary.rejected.get("no_timestamp").copied().unwrap_or(0);
        let why = if untimed > 0 {
            format!(
                ": {untimed} position report(s) carry no receive time (no NMEA 4 tag block, no \
                 $PGHP time tag); give the log's start with --untimed-start (for example \
                 --untimed-start 2024-02-08T00:00:00Z, one message a second unless \
                 --untimed-interval says otherwise; a log of minutes needs a resampling --interval of \
                 seconds too), or import a log with tag blocks"
            )
        } else {
            String::new()
        };
        bail!(
            "no position reports could be read from {} file(s){}{why}; nothing written to {}",
            summary.files.len(),
            if errors.is_empty() {
                String::new()
            } else {
                format!(" ({})", errors.join("; "))
            },
            a.out.display()
        );
    }
    let meta = TracksMeta {
        interval_s: Some(cfg.clean.interval_ms as f64 / 1000.0),
        source: Some(
            a.inputs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(" "),
        ),
        ..Default::default()
    };
    save_tracks(&a.out, &tracks, meta, &cfg, &summary, a.json, None)?;
    Ok(summary)
}

#[derive(Serialize)]
struct StatsReport {
    file: String,
    #[serde(flatten)]
    summary: ImportSummary,
    interval_s: Option<f64>,
    /// Tracks by ship class.
    by_class: BTreeMap<String, u64>,
    /// Speed over ground of all points, knots: 10th, 50th, 90th percentiles.
    sog_kn_p10_p50_p90: Option<[f64; 3]>,
}

fn run_stats(a: StatsArgs) -> Result<()> {
    let (tracks, meta) = read_tracks(&a.file)?;
    // Counters of the import that made the file, when it was an import; the track figures are
    // recomputed from the rows so the report holds for files written by other tools too.
    let mut summary: ImportSummary = match meta.extra.get("seaway.summary") {
        Some(s) => serde_json::from_str(s)
            .with_context(|| format!("{}: unreadable seaway.summary metadata", a.file.display()))?,
        None => ImportSummary::default(),
    };
    summary.describe_tracks(&tracks);
    let mut by_class = BTreeMap::new();
    for t in &tracks {
        *by_class
            .entry(t.vessel.ship_class().name().to_string())
            .or_default() += 1;
    }
    let mut sog: Vec<f64> = tracks
        .iter()
        .flat_map(|t| t.points.iter().map(|p| p.sog_kn))
        .collect();
    sog.sort_by(f64::total_cmp);
    let q = |f: f64| sog[((sog.len() - 1) as f64 * f).round() as usize];
    let report = StatsReport {
        file: a.file.display().to_string(),
        summary,
        interval_s: meta.interval_s,
        by_class,
        sog_kn_p10_p50_p90: (!sog.is_empty()).then(|| [q(0.1), q(0.5), q(0.9)]),
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("file              {}", report.file);
        if let Some(s) = &meta.source {
            println!("source            {s}");
        }
        print!("{}", report.summary.to_text());
        if let Some(i) = report.interval_s {
            println!("interval          {i} s");
        }
        println!(
            "tracks by class   {}",
            report
                .by_class
                .iter()
                .map(|(k, v)| format!("{k}: {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        if let Some([a, b, c]) = report.sog_kn_p10_p50_p90 {
            println!("SOG p10/p50/p90   {a:.1} / {b:.1} / {c:.1} kn");
        }
    }
    Ok(())
}

fn run_decode(a: DecodeArgs) -> Result<()> {
    let files = expand_inputs(&a.files)?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::with_capacity(1 << 16, stdout.lock());
    let mut total = seaway_ais::DecodeStats::default();
    let mut buf = String::with_capacity(512);
    let mut line = Vec::with_capacity(256);
    for f in &files {
        let mut r = open_input(f)?;
        let mut dec = NmeaDecoder::new();
        loop {
            line.clear();
            match r.read_until(b'\n', &mut line) {
                Ok(0) => break,
                Ok(_) => {}
                Err(e) => {
                    eprintln!("warning: {}: input ends early: {e}", f.display());
                    break;
                }
            }
            if let Some(m) = dec.feed_line(&line) {
                buf.clear();
                write_json(&mut buf, &m);
                out.write_all(buf.as_bytes())?;
            }
        }
        total.merge(&dec.finish());
    }
    out.flush()?;
    if !a.quiet {
        let s = total.summary();
        eprintln!(
            "decoded {} messages from {} sentences in {} lines; rejected: {}",
            s.messages_total,
            s.sentences,
            s.lines,
            if s.rejected.is_empty() {
                "none".into()
            } else {
                s.rejected
                    .iter()
                    .map(|(k, v)| format!("{k} {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        );
    }
    Ok(())
}

pub fn run_synth(a: SynthArgs) -> Result<ImportSummary> {
    let cfg = SynthConfig {
        region: a.region.clone(),
        start_ms: parse_utc_ms(&a.start).with_context(|| {
            format!(
                "--start: `{}` is not a UTC time such as 2024-02-08T00:00:00Z",
                a.start
            )
        })?,
        hours: a.hours,
        vessels: a.vessels,
        seed: a.seed,
        interval_ms: duration("interval", &a.interval)?,
    };
    let (tracks, meta) = generate(&cfg)?;
    let mut summary = ImportSummary::default();
    summary.describe_tracks(&tracks);
    let header = format!(
        "generated         {} vessels present at a time, seed {}",
        cfg.vessels, cfg.seed
    );
    save_tracks(&a.out, &tracks, meta, &cfg, &summary, a.json, Some(header))?;
    Ok(summary)
}

/// Writes tracks with the resolved config and the summary in their metadata, then prints the
/// summary (JSON, or text with an optional first line).
fn save_tracks(
    out: &std::path::Path,
    tracks: &[seaway_core::track::Track],
    mut meta: TracksMeta,
    cfg: &impl Serialize,
    summary: &ImportSummary,
    json: bool,
    header: Option<String>,
) -> Result<()> {
    meta.extra
        .insert("seaway.config".into(), serde_json::to_string(cfg)?);
    meta.extra
        .insert("seaway.summary".into(), serde_json::to_string(summary)?);
    write_tracks(out, tracks, &meta)?;
    if json {
        println!("{}", serde_json::to_string_pretty(summary)?);
    } else {
        if let Some(h) = header {
            println!("{h}");
        }
        print!("{}", summary.to_text());
        println!("wrote             {}", out.display());
    }
    Ok(())
}

fn run_bench(a: BenchArgs) -> Result<()> {
    let mut data = Vec::new();
    open_input(&a.file)?
        .read_to_end(&mut data)
        .with_context(|| format!("cannot read {}", a.file.display()))?;
    // Decoding alone, and with every message written as a gpsd JSON line (`ais decode`'s
    // work), in alternating passes.
    let (b, j) = bench_decode_and_json(&data, a.seconds, true);
    let j = j.expect("asked for the JSON passes");
    let fraction = j.sentences_per_s / b.sentences_per_s;
    if a.json {
        let mut v = serde_json::to_value(&b)?;
        v["json_lines_sentences_per_s"] = j.sentences_per_s.into();
        v["json_lines_messages_per_s"] = j.messages_per_s.into();
        v["json_lines_mb_per_s"] = j.mb_per_s.into();
        v["json_lines_fraction"] = fraction.into();
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "file              {} ({} bytes, {} lines, {} sentences, {} messages)",
            a.file.display(),
            b.file_bytes,
            b.lines,
            b.sentences,
            b.messages
        );
        println!(
            "passes            {} in {:.2} s, one thread",
            b.passes, b.seconds
        );
        println!("sentences/s       {:.0}", b.sentences_per_s);
        println!("messages/s        {:.0}", b.messages_per_s);
        println!("throughput        {:.1} MB/s", b.mb_per_s);
        println!(
            "to JSON lines     {:.0} sentences/s ({:.0} % of decoding alone)",
            j.sentences_per_s,
            100.0 * fraction
        );
    }
    Ok(())
}
