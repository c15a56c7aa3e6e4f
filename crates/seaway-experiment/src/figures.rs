//! The report's figures: each case's map (trajectories, traffic, currents), the training
//! curves, and the generated traffic.

use crate::CaseResult;
use seaway_ais::tracks::read_tracks;
use seaway_core::geo::LatLon;
use seaway_core::land::Land;
use seaway_core::stats::mean_std;
use seaway_core::track::Track;
use seaway_report::figure::Color;
use seaway_report::figure::Figure;
use seaway_report::figure::Item;
use seaway_report::figure::GREY;
use seaway_report::figure::LAND;
use seaway_report::figure::PALETTE;
use seaway_report::figure::SEA;
use std::path::Path;

/// A map figure of `[lon0, lon1] × [lat0, lat1]` with the embedded land, sized so that a
/// nautical mile is as long east–west as north–south.
pub(crate) fn map_base(id: &str, title: &str, lon: [f64; 2], lat: [f64; 2]) -> Figure {
    let mut f = Figure::new(id, title, "longitude (°E)", "latitude (°N)");
    f.background = SEA;
    f.x_range = lon;
    f.y_range = lat;
    let k = ((lat[0] + lat[1]) / 2.0).to_radians().cos();
    let aspect = (lat[1] - lat[0]) / ((lon[1] - lon[0]) * k);
    f.width = 900;
    let plot_w = 900.0 - 80.0;
    f.height = ((plot_w * aspect) + 88.0).clamp(300.0, 900.0) as u32;
    let bb = seaway_core::geo::BBox {
        lat_min_deg: lat[0],
        lat_max_deg: lat[1],
        lon_min_deg: lon[0],
        lon_max_deg: lon[1],
    };
    for r in Land::embedded().rings() {
        if r.bbox.intersects(&bb) {
            f.items.push(Item::Polygon {
                ring: r.points.clone(),
                fill: LAND,
            });
        }
    }
    f
}

pub(crate) fn case_map(c: &CaseResult) -> Figure {
    let s = &c.world.scenario;
    let (a, b) = (s.from(), s.to());
    let mut lat = [a.lat_deg.min(b.lat_deg), a.lat_deg.max(b.lat_deg)];
    let mut lon = [a.lon_deg.min(b.lon_deg), a.lon_deg.max(b.lon_deg)];
    for r in &c.rows {
        for e in r.episodes.iter().take(1) {
            for p in &e.track {
                lat = [lat[0].min(p[0]), lat[1].max(p[0])];
                lon = [lon[0].min(p[1]), lon[1].max(p[1])];
            }
        }
    }
    let pad = 0.25;
    let mut f = map_base(
        &format!("{}-map", c.key),
        &format!(
            "{}: trajectories (evaluation seed 0), traffic at the start, currents",
            c.key
        ),
        // More room east: marker labels are written to the right of their points.
        [lon[0] - pad, lon[1] + pad + 0.35],
        [lat[0] - pad, lat[1] + pad],
    );
    // Currents on a grid at the start time: arrows 0.15° per knot.
    let t0 = s.start_ms();
    let (nx, ny) = (12, 7);
    for i in 0..=nx {
        for j in 0..=ny {
            let p = LatLon::new(
                f.y_range[0] + (f.y_range[1] - f.y_range[0]) * j as f64 / ny as f64,
                f.x_range[0] + (f.x_range[1] - f.x_range[0]) * i as f64 / nx as f64,
            );
            if c.world.mask.is_land(p) {
                continue;
            }
            let cur = c.world.currents.current(p, t0);
            let (len, d) = (cur.speed_kn() * 0.15, cur.dir_to_deg().to_radians());
            if len > 1e-3 {
                f.items.push(Item::Arrow {
                    from: [p.lon_deg, p.lat_deg],
                    to: [p.lon_deg + len * d.sin(), p.lat_deg + len * d.cos()],
                    color: Color(70, 110, 160),
                });
            }
        }
    }
    if let Ok(tr) = c.world.traffic(0) {
        let pts: Vec<[f64; 2]> = tr
            .frame(0)
            .ships
            .iter()
            .map(|v| [v.pos.lon_deg, v.pos.lat_deg])
            .collect();
        f.items.push(Item::Points {
            pts,
            color: Color(160, 160, 160),
            radius: 1.5,
            label: Some("traffic at the start".into()),
        });
    }
    for (k, r) in c.rows.iter().enumerate() {
        if let Some(e) = r.episodes.first() {
            let pts: Vec<[f64; 2]> = e.track.iter().map(|p| [p[1], p[0]]).collect();
            f.items.push(Item::Line {
                pts,
                color: PALETTE[k % PALETTE.len()],
                width: 2.0,
                label: Some(format!("{} ({:?})", r.name, e.outcome).to_lowercase()),
            });
        }
    }
    f.items.push(Item::Marker {
        at: [a.lon_deg, a.lat_deg],
        color: Color(40, 90, 220),
        label: "start".into(),
    });
    f.items.push(Item::Marker {
        at: [b.lon_deg, b.lat_deg],
        color: Color(220, 40, 40),
        label: "destination".into(),
    });
    f
}

/// Training return against episode: the mean over seeds of a moving average, ± sd over seeds.
pub(crate) fn curves_figure(c: &CaseResult) -> Figure {
    let mut f = Figure::new(
        &format!("{}-training", c.key),
        &format!(
            "{}: training reward (moving average of 50 episodes; band ± sd over seeds)",
            c.key
        ),
        "episode",
        "episode return",
    );
    for (k, r) in c.rows.iter().enumerate() {
        if r.curves.is_empty() {
            continue;
        }
        let smooth: Vec<Vec<f64>> = r.curves.iter().map(|cv| moving_average(cv, 50)).collect();
        let n = smooth.iter().map(|v| v.len()).min().unwrap_or(0);
        if n == 0 {
            continue;
        }
        let (mut mean, mut lo, mut hi, mut xs) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            let v: Vec<f64> = smooth.iter().map(|s| s[i]).collect();
            let (m, sd) = mean_std(&v);
            xs.push(i as f64);
            mean.push(m);
            lo.push(m - sd);
            hi.push(m + sd);
        }
        let color = PALETTE[k % PALETTE.len()];
        if r.curves.len() > 1 {
            f.items.push(Item::Band {
                x: xs.clone(),
                lo,
                hi,
                color,
            });
        }
        f.items.push(Item::Line {
            pts: xs.iter().zip(&mean).map(|(&x, &y)| [x, y]).collect(),
            color,
            width: 2.0,
            label: Some(r.label.clone()),
        });
    }
    f.fit_ranges(0.03);
    f
}

pub(crate) fn moving_average(cv: &[(f64, f64)], w: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(cv.len());
    let mut sum = 0.0;
    for i in 0..cv.len() {
        sum += cv[i].1;
        if i >= w {
            sum -= cv[i - w].1;
        }
        out.push(sum / (i + 1).min(w) as f64);
    }
    out
}

/// Held-out real tracks and generated ones over the land (`None` when either file is unreadable).
pub(crate) fn traffic_figure(dir: &Path) -> Option<Figure> {
    let (held, _) = read_tracks(&dir.join("dm").join("heldout.parquet")).ok()?;
    let (gen, _) = read_tracks(&dir.join("generated.parquet")).ok()?;
    let r = seaway_core::land::DEFAULT_REGION;
    let mut f = map_base(
        "traffic-tracks",
        "Traffic: held-out real tracks (grey) and generated tracks (blue)",
        [r.lon_min_deg, r.lon_max_deg],
        [r.lat_min_deg, r.lat_max_deg],
    );
    for (tracks, color, label) in [(&held, GREY, "held-out"), (&gen, PALETTE[0], "generated")] {
        for (i, pts) in polylines(tracks).into_iter().enumerate() {
            f.items.push(Item::Line {
                pts,
                color,
                width: 1.0,
                label: (i == 0).then(|| label.to_string()),
            });
        }
    }
    Some(f)
}

/// Tracks as (lon, lat) polylines.
pub(crate) fn polylines(tracks: &[Track]) -> Vec<Vec<[f64; 2]>> {
    tracks
        .iter()
        .map(|t| t.points.iter().map(|p| [p.lon_deg, p.lat_deg]).collect())
        .collect()
}
