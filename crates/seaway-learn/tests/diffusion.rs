//! The diffusion model learns a tiny two-cluster set and its checkpoints round-trip exactly.

use seaway_core::track::{Track, TrackPoint};
use seaway_learn::diffusion::DmConfig;

/// Straight eastbound tracks at 10 kn in two clusters, 55.0°N and 56.0°N.
fn two_clusters() -> Vec<Track> {
    (0..40)
        .map(|i| {
            let lat = if i % 2 == 0 { 55.0 } else { 56.0 } + (i as f64 * 0.37).sin() * 0.01;
            Track {
                track_id: i,
                mmsi: 100 + i as u32,
                vessel: Default::default(),
                points: (0..8)
                    .map(|k| TrackPoint {
                        time_ms: k * 60_000,
                        lat_deg: lat,
                        lon_deg: 5.0 + (i % 5) as f64 * 0.1 + k as f64 * 0.003,
                        sog_kn: 10.0,
                        cog_deg: 90.0,
                        heading_deg: None,
                    })
                    .collect(),
            }
        })
        .collect()
}

#[test]
fn a_briefly_trained_model_generates_both_clusters_and_checkpoints_round_trip() {
    let dir = std::env::temp_dir().join(format!("seaway-dm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = DmConfig {
        len: 8,
        diffusion_steps: 100,
        channels: 32,
        blocks: 2,
        batch_size: 64,
        learning_rate: 2e-3,
        stride: 1,
        frame: "region".into(),
        ..DmConfig::default()
    };
    seaway_learn::traffic::create(&dir, two_clusters(), 60_000, cfg, 1500, 0.0, 3, "test").unwrap();
    let st = seaway_learn::traffic::train(&dir, &mut |_, _, _| {}).unwrap();
    assert_eq!(st.steps, 1500);
    let (rc, dm, _) = seaway_learn::traffic::load(&dir).unwrap();
    let x = dm.sample(200, None, 9);
    let tracks = dm.to_tracks(&x, 0, 60_000, &[], &rc.centroids, 9);
    let mean_lat: Vec<f64> = tracks
        .iter()
        .map(|t| t.points.iter().map(|p| p.lat_deg).sum::<f64>() / t.points.len() as f64)
        .collect();
    let mut h = [0usize; 12];
    for l in &mean_lat {
        h[(((l - 54.75) / 0.125).floor().clamp(0.0, 11.0)) as usize] += 1;
    }
    eprintln!("histogram 54.75..56.25 by 0.125°: {h:?}");
    let south = mean_lat
        .iter()
        .filter(|l| (**l - 55.0).abs() < 0.15)
        .count();
    let north = mean_lat
        .iter()
        .filter(|l| (**l - 56.0).abs() < 0.15)
        .count();
    // Both modes, each with at least a quarter of the samples (a model that collapsed to one
    // cluster, or to their mean, fails).
    assert!(
        south >= 50 && north >= 50,
        "south {south}, north {north} of 200"
    );
    let middle = mean_lat
        .iter()
        .filter(|l| (**l - 55.5).abs() < 0.15)
        .count();
    assert!(middle * 3 < south.min(north), "{middle} at the midpoint");

    // The checkpoint reloads to the same weights: the same seed samples the same tracks.
    let (_, again, _) = seaway_learn::traffic::load(&dir).unwrap();
    assert_eq!(dm.sample(4, Some(10), 1), again.sample(4, Some(10), 1));
}
