//! The real data sets import into tracks: counts from the files themselves (checked with grep
//! and awk) and values decoded by hand.

mod common;

use seaway_ais::clean::CleanConfig;
use seaway_ais::import::{import, ImportConfig};
use seaway_core::geo::LatLon;
use seaway_core::time::{parse_utc_ms, MS_PER_MIN, MS_PER_S};

fn cfg(interval_ms: i64) -> ImportConfig {
    ImportConfig::new(
        CleanConfig {
            interval_ms,
            ..Default::default()
        },
        Default::default(),
    )
}

#[test]
fn dma_nmea_stream_with_fragments_and_pghp_times() {
    let (tracks, s) = import(
        &[common::ais("dma_stream_2010-06-11.nmea")],
        &cfg(10 * MS_PER_S),
    )
    .unwrap();
    // `wc -l`: 8,551 lines; `grep -c '^!'`: 4,500 sentences; `cut -c2-3 | uniq -c` for talkers.
    assert_eq!(s.lines, 8551);
    assert_eq!(s.sentences, 4500);
    let talkers: Vec<(&str, u64)> = s
        .sentences_by_talker
        .iter()
        .map(|(k, v)| (k.as_str(), *v))
        .collect();
    assert_eq!(
        talkers,
        [
            ("--", 18),
            ("AB", 276),
            ("AI", 1118),
            ("BS", 3065),
            ("BY", 13),
            ("SS", 10)
        ]
    );
    // Type 5 static reports span two fragments: they must reassemble.
    assert!(s.messages["5"] > 300, "{:?}", s.messages);
    assert!(s.tracks > 400 && s.vessels > 400, "{} tracks", s.tracks);
    // Hand-decoded: line 8, `!BSVDM,1,1,,A,13:WB@0vC2PmgjpP…`, PGHP time 11:46:12.470: MMSI
    // 212456000 at 57.033167 N 11.741167 E, 19.4 kn, COG 341.0.
    let t = tracks
        .iter()
        .find(|t| t.mmsi == 212_456_000)
        .expect("track of 212456000");
    let p = t
        .points
        .iter()
        .find(|p| p.time_ms == parse_utc_ms("2010-06-11T11:46:20Z").unwrap())
        .expect("point at 11:46:20");
    let d = LatLon::new(p.lat_deg, p.lon_deg).distance_nm(LatLon::new(57.033167, 11.741167));
    assert!(d < 0.1, "{d} nm from the hand-decoded fix");
    assert!((p.sog_kn - 19.4).abs() < 0.5, "sog {}", p.sog_kn);
    assert!((p.cog_deg - 341.0).abs() < 3.0, "cog {}", p.cog_deg);
}

#[test]
fn danish_north_sea_csv() {
    let (tracks, s) = import(
        &[common::ais("northsea_2022-11-01_0935-1035.csv.gz")],
        &cfg(MS_PER_MIN),
    )
    .unwrap();
    assert_eq!(s.lines, 50_142);
    assert_eq!(s.files[0].format, "dma");
    assert!(s.tracks >= 80, "{} tracks", s.tracks);
    // First row: vessel 1 at 09:35:36, 55.735305 N 6.835648 E, 12.5 kn, Cargo, 90 m × 13 m.
    let t = tracks.iter().find(|t| t.mmsi == 1).expect("vessel 1");
    assert_eq!(t.vessel.length_m, Some(90.0));
    assert_eq!(t.vessel.beam_m, Some(13.0));
    assert_eq!(t.vessel.ship_type, Some(70));
    assert_eq!(t.vessel.name.as_deref(), Some("Vessel 1"));
    let p = t.points[0];
    assert_eq!(p.time_ms, parse_utc_ms("2022-11-01T09:36:00Z").unwrap());
    let d = LatLon::new(p.lat_deg, p.lon_deg).distance_nm(LatLon::new(55.735305, 6.835648));
    assert!(d < 0.1, "24 s at 12.5 kn is 0.08 nm: got {d}");
    assert!((p.sog_kn - 12.5).abs() < 1.0);
    // The set has no COG: it is derived from the fixes, and the heading column says 30°.
    assert!((p.cog_deg - 30.0).abs() < 15.0, "derived cog {}", p.cog_deg);
}

#[test]
fn marinecadastre_csv() {
    let (tracks, s) = import(
        &[common::ais("marinecadastre_2022-01-03_first99999.csv.gz")],
        &cfg(MS_PER_MIN),
    )
    .unwrap();
    assert_eq!(s.lines, 99_999);
    assert_eq!(s.files[0].format, "marinecadastre");
    // awk: five rows carry the 10-digit MMSI 1072211352.
    assert_eq!(s.rejected["csv_bad_mmsi"], 5);
    let t = tracks
        .iter()
        .find(|t| t.mmsi == 351_867_000)
        .expect("PU LAN HAI");
    assert_eq!(t.vessel.name.as_deref(), Some("PU LAN HAI"));
    assert_eq!(t.vessel.ship_type, Some(70));
    assert_eq!(t.vessel.length_m, Some(189.0));
    assert_eq!(t.vessel.beam_m, Some(32.0));
    assert_eq!(t.vessel.draught_m, Some(12.8));
    assert_eq!(t.vessel.imo, Some(9_546_095));
    let p = t.points[0];
    assert!(LatLon::new(p.lat_deg, p.lon_deg).distance_nm(LatLon::new(29.73063, -95.27558)) < 0.01);
}
