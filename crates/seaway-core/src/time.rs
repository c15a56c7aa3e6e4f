//! UTC time as Unix milliseconds, with the parsers AIS exports need.

use chrono::{DateTime, NaiveDate, NaiveDateTime, Utc};

/// Milliseconds since 1970-01-01T00:00:00Z.
pub type UnixMs = i64;

pub const MS_PER_S: i64 = 1000;
pub const MS_PER_MIN: i64 = 60_000;
pub const MS_PER_H: i64 = 3_600_000;

/// Parses the timestamp formats seen in AIS CSV exports, all taken as UTC:
/// `2022-01-03T00:00:00` (MarineCadastre), `2022-11-01 09:35:36`, `01/11/2022 00:00:00` (DMA,
/// day first), with optional fractional seconds and a `Z` or `+00:00` suffix, and plain Unix
/// seconds. Returns `None` for anything else.
pub fn parse_utc_ms(s: &str) -> Option<UnixMs> {
    let s = s.trim();
    if s.is_empty() {
        return None;
    }
    if s.bytes().all(|b| b.is_ascii_digit()) && s.len() <= 11 {
        return s.parse::<i64>().ok().map(|v| v * MS_PER_S);
    }
    if let Ok(dt) = DateTime::parse_from_rfc3339(s) {
        return Some(dt.with_timezone(&Utc).timestamp_millis());
    }
    let s = s
        .strip_suffix('Z')
        .or_else(|| s.strip_suffix(" UTC"))
        .unwrap_or(s);
    const FORMATS: [&str; 6] = [
        "%Y-%m-%dT%H:%M:%S%.f",
        "%Y-%m-%d %H:%M:%S%.f",
        "%Y-%m-%dT%H:%M",
        "%Y-%m-%d %H:%M",
        "%d/%m/%Y %H:%M:%S%.f",
        "%Y/%m/%d %H:%M:%S%.f",
    ];
    FORMATS
        .iter()
        .find_map(|f| NaiveDateTime::parse_from_str(s, f).ok())
        .or_else(|| {
            NaiveDate::parse_from_str(s, "%Y-%m-%d")
                .ok()
                .and_then(|d| d.and_hms_opt(0, 0, 0))
        })
        .map(|dt| dt.and_utc().timestamp_millis())
}

/// Builds a timestamp from calendar fields, `None` when they are not a real UTC instant.
pub fn from_fields(
    year: i32,
    month: u32,
    day: u32,
    hour: u32,
    min: u32,
    sec: u32,
    ms: u32,
) -> Option<UnixMs> {
    NaiveDate::from_ymd_opt(year, month, day)
        .and_then(|d| d.and_hms_milli_opt(hour, min, sec, ms))
        .map(|dt| dt.and_utc().timestamp_millis())
}

/// ISO 8601 in UTC with second precision (`2024-02-08T00:00:00Z`); milliseconds when present.
pub fn format_utc(ms: UnixMs) -> String {
    match DateTime::<Utc>::from_timestamp_millis(ms) {
        Some(dt) if ms % 1000 == 0 => dt.format("%Y-%m-%dT%H:%M:%SZ").to_string(),
        Some(dt) => dt.format("%Y-%m-%dT%H:%M:%S%.3fZ").to_string(),
        None => format!("invalid-time({ms})"),
    }
}

/// Parses a duration such as `10m`, `30m`, `1h`, `90s`, `2h30m` or `1d` into milliseconds.
pub fn parse_duration_ms(s: &str) -> Result<i64, String> {
    let s = s.trim();
    if s.is_empty() {
        return Err("empty duration".into());
    }
    let mut total = 0i64;
    let mut num = String::new();
    for c in s.chars() {
        if c.is_ascii_digit() || c == '.' {
            num.push(c);
            continue;
        }
        let unit = match c {
            's' => MS_PER_S,
            'm' => MS_PER_MIN,
            'h' => MS_PER_H,
            'd' => 24 * MS_PER_H,
            _ => return Err(format!("`{s}`: unknown unit `{c}` (use s, m, h or d)")),
        };
        let v: f64 = num
            .parse()
            .map_err(|_| format!("`{s}`: a number must precede `{c}`"))?;
        total += (v * unit as f64).round() as i64;
        num.clear();
    }
    if !num.is_empty() {
        return Err(format!("`{s}`: give a unit after {num} (s, m, h or d)"));
    }
    if total <= 0 {
        return Err(format!("`{s}`: duration must be positive"));
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_export_formats() {
        let t = 1_641_168_000_000; // 2022-01-03T00:00:00Z
        assert_eq!(parse_utc_ms("2022-01-03T00:00:00"), Some(t));
        assert_eq!(parse_utc_ms("2022-01-03 00:00:00"), Some(t));
        assert_eq!(parse_utc_ms("2022-01-03T00:00:00Z"), Some(t));
        assert_eq!(parse_utc_ms("2022-01-03T01:00:00+01:00"), Some(t));
        assert_eq!(parse_utc_ms("03/01/2022 00:00:00"), Some(t));
        assert_eq!(parse_utc_ms("1641168000"), Some(t));
        assert_eq!(parse_utc_ms("2022-01-03T00:00:00.500"), Some(t + 500));
        assert_eq!(parse_utc_ms("yesterday"), None);
        assert_eq!(format_utc(t), "2022-01-03T00:00:00Z");
    }

    #[test]
    fn durations() {
        assert_eq!(parse_duration_ms("10m"), Ok(600_000));
        assert_eq!(parse_duration_ms("2h30m"), Ok(9_000_000));
        assert_eq!(parse_duration_ms("90s"), Ok(90_000));
        assert!(parse_duration_ms("10").is_err());
        assert!(parse_duration_ms("10x").is_err());
        assert!(parse_duration_ms("0m").is_err());
    }
}
