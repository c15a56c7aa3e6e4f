//! The diffusion model learns a tiny two-cluster set and its checkpoints round-trip exactly.

use seaway_core::track::{Track, TrackPoint};
use seaway_traffic_model::diffusion::DmConfig;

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

/// The models' initial weights come from the backend's one seeded generator: tests that build
/// models one at a time stay reproducible.
static ONE_MODEL_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Holds the one-model lock and gives an empty model folder.
fn alone(name: &str) -> (std::sync::MutexGuard<'static, ()>, std::path::PathBuf) {
    let guard = ONE_MODEL_AT_A_TIME
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    let dir = std::env::temp_dir().join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    (guard, dir)
}

/// A small, fast model of 8-point windows (the default frame).
fn small() -> DmConfig {
    DmConfig {
        len: 8,
        diffusion_steps: 100,
        channels: 32,
        blocks: 2,
        batch_size: 64,
        learning_rate: 2e-3,
        stride: 1,
        ..DmConfig::default()
    }
}

#[test]
fn a_briefly_trained_model_generates_both_clusters_and_checkpoints_round_trip() {
    let (_one, dir) = alone("seaway-dm");
    let cfg = DmConfig {
        frame: "region".into(),
        ..small()
    };
    seaway_traffic_model::model::create(&dir, two_clusters(), 60_000, cfg, 1500, 0.0, 3, "test")
        .unwrap();
    let st = seaway_traffic_model::model::train(&dir, &mut |_, _, _| {}).unwrap();
    assert_eq!(st.steps, 1500);
    let (rc, dm, _) = seaway_traffic_model::model::load(&dir).unwrap();
    let (x, places) = dm.generate(200, &rc.centroids, None, None, 9);
    let tracks = dm.to_tracks(&x, &places, 0, 60_000, &[], 9);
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
    let (_, again, _) = seaway_traffic_model::model::load(&dir).unwrap();
    assert_eq!(
        dm.sample(4, &[], Some(10), 1),
        again.sample(4, &[], Some(10), 1)
    );
    // Asked for none, the samplers give none (the batched kernels panicked on an empty batch).
    assert!(dm.sample(0, &[], Some(10), 1).is_empty());
    assert!(dm.sample(0, &[], None, 1).is_empty());
}

/// In the velocity frame (the default) the model outputs displacements, and conditioned on
/// place (`--place`) it learns where which motion belongs: a briefly trained model of eastbound ships in a southern lane and
/// northbound ships in a northern one, 10 kn each, sails 1/6 nm a minute, placed near the
/// training tracks but not on them, each the way its lane runs (without the place, 96 of 200).
#[test]
fn the_velocity_frame_learns_step_lengths_and_headings_by_place() {
    let (_one, dir) = alone("seaway-dmv");
    let tracks: Vec<Track> = (0..40)
        .map(|i| {
            let north = i % 2 == 0;
            // Northbound ships lie a degree north of the eastbound ones.
            let lat0 = if north { 56.0 } else { 55.0 } + (i / 2 % 10) as f64 * 0.05;
            let lon0 = 5.0 + (i % 7) as f64 * 0.04;
            let step_deg = 10.0 / 60.0 / 60.0;
            Track {
                track_id: i,
                mmsi: 100 + i as u32,
                vessel: Default::default(),
                points: (0..8)
                    .map(|k| TrackPoint {
                        time_ms: k * 60_000,
                        lat_deg: lat0 + if north { k as f64 * step_deg } else { 0.0 },
                        lon_deg: lon0
                            + if north {
                                0.0
                            } else {
                                k as f64 * step_deg / lat0.to_radians().cos()
                            },
                        sog_kn: 10.0,
                        cog_deg: if north { 0.0 } else { 90.0 },
                        heading_deg: None,
                    })
                    .collect(),
            }
        })
        .collect();
    let cfg = DmConfig {
        condition_on_place: true,
        ..small()
    };
    assert_eq!(cfg.frame, "velocity", "the default frame");
    assert!(cfg.conditioned());
    seaway_traffic_model::model::create(&dir, tracks.clone(), 60_000, cfg, 1500, 0.0, 3, "test")
        .unwrap();
    seaway_traffic_model::model::train(&dir, &mut |_, _, _| {}).unwrap();
    let (rc, dm, _) = seaway_traffic_model::model::load(&dir).unwrap();
    // Neighbouring tracks are 1.7–3 nm apart: the placement's jitter is of that order.
    let bw_nm = rc.centroids.bandwidth_deg * 60.0;
    assert!((0.3..6.0).contains(&bw_nm), "bandwidth {bw_nm} nm");
    let (x, places) = dm.generate(200, &rc.centroids, None, Some(20), 4);
    let gen = dm.to_tracks(&x, &places, 0, 60_000, &[], 4);
    let mut steps = Vec::new();
    let (mut east, mut north, mut own_lane) = (0, 0, 0);
    for t in &gen {
        let (a, b) = (&t.points[0], &t.points[7]);
        let dn = (b.lat_deg - a.lat_deg) * 60.0;
        let de = (b.lon_deg - a.lon_deg) * 60.0 * a.lat_deg.to_radians().cos();
        let bearing = de.atan2(dn).to_degrees().rem_euclid(360.0);
        let northern = a.lat_deg > 55.75;
        if (bearing - 90.0).abs() < 15.0 {
            east += 1;
            own_lane += usize::from(!northern);
        } else if !(15.0..=345.0).contains(&bearing) {
            north += 1;
            own_lane += usize::from(northern);
        }
        steps.push(dn.hypot(de) / 7.0);
    }
    // Without the place a model mixes the two lanes' headings about half and half.
    assert!(own_lane >= 170, "{own_lane} of 200 sail their lane's way");
    steps.sort_by(f64::total_cmp);
    let median = steps[steps.len() / 2];
    assert!((median - 1.0 / 6.0).abs() < 0.03, "median step {median} nm");
    assert!(
        east >= 50 && north >= 50,
        "east {east}, north {north} of 200"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The moving average of the weights (`ema_decay`) is saved with each checkpoint and restored
/// with it: a training stopped half-way and resumed ends with the moving average an
/// uninterrupted one has, and sampling uses it (the last weights sample differently).
#[test]
fn the_weights_moving_average_checkpoints_and_resumes_exactly() {
    let (_one, dir) = alone("seaway-dm-ema");
    let cfg = DmConfig {
        ema_decay: 0.99,
        ..small()
    };
    let whole = dir.join("whole");
    let halves = dir.join("halves");
    for (d, steps) in [(&whole, 200), (&halves, 100)] {
        seaway_traffic_model::model::create(
            d,
            two_clusters(),
            60_000,
            cfg.clone(),
            steps,
            0.0,
            3,
            "t",
        )
        .unwrap();
        seaway_traffic_model::model::train(d, &mut |_, _, _| {}).unwrap();
    }
    seaway_traffic_model::model::extend(&halves, 200).unwrap();
    let st = seaway_traffic_model::model::train(&halves, &mut |_, _, _| {}).unwrap();
    assert_eq!(st.steps, 200);
    let (_, a, _) = seaway_traffic_model::model::load(&whole).unwrap();
    let (_, mut b, _) = seaway_traffic_model::model::load(&halves).unwrap();
    assert!(a.ema.is_some() && b.ema.is_some());
    let ema = b.sample(4, &[], Some(10), 1);
    assert_eq!(a.sample(4, &[], Some(10), 1), ema);
    b.sample_raw_weights = true;
    assert_ne!(
        b.sample(4, &[], Some(10), 1),
        ema,
        "sampling uses the average"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
