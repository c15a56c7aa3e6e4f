//! Pictures of a scene to look at: the three observation channels side by side above a map of
//! the whole region (land, traffic, the own ship's track so far, its observation window, the
//! destination and its arrival circle ω(e)).

use crate::env::NavEnv;
use seaway_core::canvas::{ramp, Canvas, Rgb};
use seaway_core::geo::LatLon;

const SEA: Rgb = [18, 52, 86];
const LAND: Rgb = [196, 178, 128];
const TRAFFIC: Rgb = [220, 220, 220];
const OWN: Rgb = [255, 210, 0];
const TRACK: Rgb = [235, 64, 52];
const DEST: Rgb = [230, 80, 230];
const START: Rgb = [80, 220, 100];

/// Scale of each observation pixel in the picture.
const CHANNEL_SCALE: usize = 4;

/// Renders `env`'s current observation and scene. Layout: occupancy, SOG and COG channels
/// (each P·4 pixels square, left to right) above the region map of the same total width.
pub fn scene(env: &NavEnv) -> Canvas {
    let s = &env.world.scenario;
    let p = s.observation.pixels;
    let side = p * CHANNEL_SCALE;
    let width = 3 * side;
    let obs = env.observation();
    let mut top = Canvas::new(width, side, [0, 0, 0]);
    for ch in 0..3 {
        for r in 0..p {
            for c in 0..p {
                let v = obs.image[ch * p * p + r * p + c];
                let occupied = obs.image[r * p + c] > 0.0;
                let colour = match ch {
                    0 => [(v * 255.0) as u8; 3],
                    _ if occupied => ramp(v),
                    _ => [0, 0, 0],
                };
                let (x0, y0) = (
                    (ch * side + c * CHANNEL_SCALE) as i64,
                    (r * CHANNEL_SCALE) as i64,
                );
                top.rect(
                    x0,
                    y0,
                    x0 + CHANNEL_SCALE as i64 - 1,
                    y0 + CHANNEL_SCALE as i64 - 1,
                    colour,
                );
            }
        }
        if ch > 0 {
            top.line(
                (ch * side) as i64,
                0,
                (ch * side) as i64,
                side as i64,
                [90, 90, 90],
            );
        }
    }

    // Equirectangular map of the region, scaled by cos(mid-latitude).
    let b = s.region.bbox();
    let lat_mid = ((b.lat_min_deg + b.lat_max_deg) / 2.0).to_radians().cos();
    let deg_per_px = (b.lon_max_deg - b.lon_min_deg) / width as f64;
    let height = (((b.lat_max_deg - b.lat_min_deg) / (deg_per_px / lat_mid)).round() as usize)
        .clamp(64, 4 * width);
    let lat_per_px = (b.lat_max_deg - b.lat_min_deg) / height as f64;
    let mut map = Canvas::new(width, height, SEA);
    for y in 0..height {
        for x in 0..width {
            let q = LatLon::new(
                b.lat_max_deg - (y as f64 + 0.5) * lat_per_px,
                b.lon_min_deg + (x as f64 + 0.5) * deg_per_px,
            );
            if env.world.mask.is_land_raster(q) {
                map.set(x as i64, y as i64, LAND);
            }
        }
    }
    let to_px = |q: LatLon| {
        (
            ((q.lon_deg - b.lon_min_deg) / deg_per_px) as i64,
            ((b.lat_max_deg - q.lat_deg) / lat_per_px) as i64,
        )
    };
    for t in &env.traffic().frame(env.k).ships {
        let (x, y) = to_px(t.pos);
        map.dot(x, y, 1, TRAFFIC);
    }
    // The arrival circle ω(e) around the destination.
    let dest = s.to();
    let omega = env.omega_nm();
    for i in 0..360 {
        let (x, y) = to_px(dest.destination(i as f64, omega));
        map.set(x, y, DEST);
    }
    map.dot(to_px(dest).0, to_px(dest).1, 3, DEST);
    map.dot(to_px(s.from()).0, to_px(s.from()).1, 3, START);
    for w in env.metrics.track.windows(2) {
        let (a, c) = (
            to_px(LatLon::new(w[0][0], w[0][1])),
            to_px(LatLon::new(w[1][0], w[1][1])),
        );
        map.line(a.0, a.1, c.0, c.1, TRACK);
    }
    // The observation window (north-up square; heading-up images turn inside it).
    let half = s.observation.window_nm / 2.0;
    let pos = env.state.pos;
    let nw = to_px(pos.destination(0.0, half).destination(270.0, half));
    let se = to_px(pos.destination(180.0, half).destination(90.0, half));
    map.frame(nw.0, nw.1, se.0, se.1, [255, 255, 255]);
    let (x, y) = to_px(pos);
    map.dot(x, y, 3, OWN);

    let mut out = Canvas::new(width, side + 4 + height, [40, 40, 40]);
    out.blit(&top, 0, 0);
    out.blit(&map, 0, side + 4);
    out
}
