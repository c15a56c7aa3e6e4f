//! Land: polygons for maps and exact tests, and a raster mask for tests at step rate.
//!
//! The embedded default is Natural Earth 1:10m land (public domain; packaged in the npm module
//! `world-atlas` 2.0.2), clipped to 0–12°N, 74–90°E and simplified to 0.004° (about 0.24 nm) by
//! `tools/make_land_clip.py`. "Made with Natural Earth."

use crate::geo::{BBox, LatLon};
use std::sync::OnceLock;

/// The default region of docs/design/spec.md section 5: the sea south of Sri Lanka.
pub const DEFAULT_REGION: BBox = BBox::new(2.0, 10.0, 76.0, 88.0);

const EMBEDDED: &str = include_str!("../data/land_default.json");

#[derive(Debug, thiserror::Error)]
pub enum LandError {
    #[error("land polygons: invalid JSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("land polygons: {0}")]
    Shape(String),
    #[error("{0}")]
    File(String),
}

/// One closed ring of (lon, lat) vertices; the closing vertex is implicit.
#[derive(Debug, Clone)]
pub struct Ring {
    pub points: Vec<[f64; 2]>,
    pub bbox: BBox,
}

impl Ring {
    fn new(points: Vec<[f64; 2]>) -> Self {
        let mut bbox = BBox::empty();
        for p in &points {
            bbox.extend(LatLon::new(p[1], p[0]));
        }
        Self { points, bbox }
    }

    /// Even-odd crossing test for the point (lon x, lat y).
    fn crosses(&self, x: f64, y: f64) -> bool {
        let pts = &self.points;
        let mut inside = false;
        let mut j = pts.len() - 1;
        for i in 0..pts.len() {
            let (xi, yi) = (pts[i][0], pts[i][1]);
            let (xj, yj) = (pts[j][0], pts[j][1]);
            if (yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi {
                inside = !inside;
            }
            j = i;
        }
        inside
    }
}

/// A set of land rings. Holes are rings too: the even-odd rule over all rings gives land.
#[derive(Debug, Clone)]
pub struct Land {
    rings: Vec<Ring>,
    source: String,
}

impl Land {
    /// The embedded Natural Earth clip of the default region (parsed once).
    pub fn embedded() -> &'static Land {
        static LAND: OnceLock<Land> = OnceLock::new();
        LAND.get_or_init(|| {
            #[derive(serde::Deserialize)]
            struct Doc {
                source: String,
                rings: Vec<Vec<[f64; 2]>>,
            }
            let doc: Doc =
                serde_json::from_str(EMBEDDED).expect("embedded land clip is valid JSON");
            Land {
                rings: doc.rings.into_iter().map(Ring::new).collect(),
                source: doc.source,
            }
        })
    }

    /// Land from a GeoJSON file, plain or gzip-compressed; errors name the file.
    pub fn read_file(p: &std::path::Path) -> Result<Land, LandError> {
        let bytes = crate::io::read_maybe_gzip(p)
            .map_err(|e| LandError::File(format!("cannot read {}: {e}", p.display())))?;
        let text = String::from_utf8(bytes)
            .map_err(|e| LandError::File(format!("{}: not UTF-8: {e}", p.display())))?;
        Land::from_geojson(&text, &p.display().to_string())
    }

    /// Land from GeoJSON text: a FeatureCollection, Feature, Polygon or MultiPolygon.
    pub fn from_geojson(text: &str, source: &str) -> Result<Land, LandError> {
        let v: serde_json::Value = serde_json::from_str(text)?;
        let mut rings = Vec::new();
        collect_rings(&v, &mut rings)?;
        if rings.is_empty() {
            return Err(LandError::Shape("no Polygon or MultiPolygon found".into()));
        }
        Ok(Land {
            rings,
            source: source.to_string(),
        })
    }

    pub fn source(&self) -> &str {
        &self.source
    }

    pub fn rings(&self) -> &[Ring] {
        &self.rings
    }

    /// Exact test: is the point on land?
    pub fn contains(&self, p: LatLon) -> bool {
        let mut inside = false;
        for r in &self.rings {
            if r.bbox.contains(p) && r.crosses(p.lon_deg, p.lat_deg) {
                inside = !inside;
            }
        }
        inside
    }

    /// A raster mask over `bbox` with square cells of `cell_deg` for tests at step rate.
    pub fn mask(&self, bbox: BBox, cell_deg: f64) -> LandMask {
        LandMask::build(self, bbox, cell_deg)
    }
}

fn collect_rings(v: &serde_json::Value, out: &mut Vec<Ring>) -> Result<(), LandError> {
    let ring_of = |r: &serde_json::Value| -> Result<Ring, LandError> {
        let pts = r
            .as_array()
            .ok_or_else(|| LandError::Shape("ring is not an array".into()))?
            .iter()
            .map(|p| {
                let a = p.as_array().filter(|a| a.len() >= 2);
                match a.and_then(|a| Some([a[0].as_f64()?, a[1].as_f64()?])) {
                    Some(xy) => Ok(xy),
                    None => Err(LandError::Shape(format!("bad coordinate {p}"))),
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Ring::new(pts))
    };
    match v.get("type").and_then(|t| t.as_str()) {
        Some("FeatureCollection") => {
            for f in v
                .get("features")
                .and_then(|f| f.as_array())
                .into_iter()
                .flatten()
            {
                collect_rings(f, out)?;
            }
        }
        Some("Feature") => {
            if let Some(g) = v.get("geometry") {
                collect_rings(g, out)?;
            }
        }
        Some("GeometryCollection") => {
            for g in v
                .get("geometries")
                .and_then(|f| f.as_array())
                .into_iter()
                .flatten()
            {
                collect_rings(g, out)?;
            }
        }
        Some("Polygon") => {
            for r in v
                .get("coordinates")
                .and_then(|c| c.as_array())
                .into_iter()
                .flatten()
            {
                out.push(ring_of(r)?);
            }
        }
        Some("MultiPolygon") => {
            for poly in v
                .get("coordinates")
                .and_then(|c| c.as_array())
                .into_iter()
                .flatten()
            {
                for r in poly.as_array().into_iter().flatten() {
                    out.push(ring_of(r)?);
                }
            }
        }
        _ => {}
    }
    out.retain(|r| r.points.len() >= 3);
    Ok(())
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[repr(u8)]
enum Cell {
    Sea = 0,
    Land = 1,
    Coast = 2,
}

/// A land raster: each cell is sea, land, or coast (an edge passes through it, so the exact
/// polygon test decides). Outside its box everything counts as sea.
#[derive(Debug, Clone)]
pub struct LandMask {
    bbox: BBox,
    cell_deg: f64,
    rows: usize,
    cols: usize,
    cells: Vec<Cell>,
    land: Land,
    fine: BitRaster,
}

/// A land bit raster at a quarter of the mask's cell, exact at each cell's centre (scanline
/// even-odd fill), for painting observation images where an exact test per pixel is too slow.
#[derive(Debug, Clone)]
struct BitRaster {
    cell_deg: f64,
    rows: usize,
    cols: usize,
    /// Row-major bits, each row padded to whole words.
    words_per_row: usize,
    bits: Vec<u64>,
}

impl BitRaster {
    fn build(land: &Land, bbox: BBox, cell_deg: f64) -> BitRaster {
        let rows = (((bbox.lat_max_deg - bbox.lat_min_deg) / cell_deg).ceil() as usize).max(1);
        let cols = (((bbox.lon_max_deg - bbox.lon_min_deg) / cell_deg).ceil() as usize).max(1);
        let words_per_row = cols.div_ceil(64);
        let mut bits = vec![0u64; rows * words_per_row];
        // Crossings of every edge with the centre line of each row it spans.
        let mut xs: Vec<Vec<f64>> = vec![Vec::new(); rows];
        let row_y = |r: usize| bbox.lat_min_deg + (r as f64 + 0.5) * cell_deg;
        for ring in &land.rings {
            let pts = &ring.points;
            let mut j = pts.len() - 1;
            for i in 0..pts.len() {
                let ([xi, yi], [xj, yj]) = (pts[i], pts[j]);
                j = i;
                let (lo, hi) = (yi.min(yj), yi.max(yj));
                let r0 = ((lo - bbox.lat_min_deg) / cell_deg - 0.5).ceil().max(0.0) as usize;
                let r1 = ((hi - bbox.lat_min_deg) / cell_deg - 0.5).floor();
                if r1 < 0.0 {
                    continue;
                }
                let r_hi = (r1 as usize).min(rows - 1);
                for (r, row_xs) in xs.iter_mut().enumerate().take(r_hi + 1).skip(r0) {
                    let y = row_y(r);
                    // The same half-open rule as `Ring::crosses`.
                    if (yi > y) != (yj > y) {
                        row_xs.push((xj - xi) * (y - yi) / (yj - yi) + xi);
                    }
                }
            }
        }
        for (r, row) in xs.iter_mut().enumerate() {
            row.sort_unstable_by(f64::total_cmp);
            for pair in row.chunks_exact(2) {
                // Columns whose centre x satisfies pair[0] < x < pair[1] (a point is inside
                // when an odd number of crossings lie to its right).
                let c0 = ((pair[0] - bbox.lon_min_deg) / cell_deg - 0.5).floor() + 1.0;
                let c1 = ((pair[1] - bbox.lon_min_deg) / cell_deg - 0.5).ceil() - 1.0;
                let c0 = c0.max(0.0) as usize;
                if c1 < 0.0 {
                    continue;
                }
                for c in c0..=(c1 as usize).min(cols - 1) {
                    bits[r * words_per_row + c / 64] |= 1 << (c % 64);
                }
            }
        }
        BitRaster {
            cell_deg,
            rows,
            cols,
            words_per_row,
            bits,
        }
    }

    #[inline]
    fn get(&self, bbox: &BBox, p: LatLon) -> bool {
        let r = (p.lat_deg - bbox.lat_min_deg) / self.cell_deg;
        let c = (p.lon_deg - bbox.lon_min_deg) / self.cell_deg;
        if !(r >= 0.0 && c >= 0.0) {
            return false;
        }
        let (r, c) = (r as usize, c as usize);
        if r >= self.rows || c >= self.cols {
            return false;
        }
        self.bits[r * self.words_per_row + c / 64] >> (c % 64) & 1 == 1
    }
}

impl LandMask {
    fn build(land: &Land, bbox: BBox, cell_deg: f64) -> LandMask {
        let rows = (((bbox.lat_max_deg - bbox.lat_min_deg) / cell_deg).ceil() as usize).max(1);
        let cols = (((bbox.lon_max_deg - bbox.lon_min_deg) / cell_deg).ceil() as usize).max(1);
        let mut cells = vec![Cell::Sea; rows * cols];
        // Keep only rings near the box, so exact tests stay cheap.
        let rings: Vec<Ring> = land
            .rings
            .iter()
            .filter(|r| r.bbox.intersects(&bbox))
            .cloned()
            .collect();
        let near = Land {
            rings,
            source: land.source.clone(),
        };
        // Mark cells that an edge passes through (sampled at an eighth of a cell).
        for r in &near.rings {
            let n = r.points.len();
            for i in 0..n {
                let a = r.points[i];
                let b = r.points[(i + 1) % n];
                let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                let steps = ((len / (cell_deg / 8.0)).ceil() as usize).max(1);
                for s in 0..=steps {
                    let f = s as f64 / steps as f64;
                    let (x, y) = (a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f);
                    let c = ((x - bbox.lon_min_deg) / cell_deg).floor();
                    let rr = ((y - bbox.lat_min_deg) / cell_deg).floor();
                    if c >= 0.0 && rr >= 0.0 && (c as usize) < cols && (rr as usize) < rows {
                        cells[rr as usize * cols + c as usize] = Cell::Coast;
                    }
                }
            }
        }
        for row in 0..rows {
            for col in 0..cols {
                let idx = row * cols + col;
                if cells[idx] == Cell::Coast {
                    continue;
                }
                let p = LatLon::new(
                    bbox.lat_min_deg + (row as f64 + 0.5) * cell_deg,
                    bbox.lon_min_deg + (col as f64 + 0.5) * cell_deg,
                );
                if near.contains(p) {
                    cells[idx] = Cell::Land;
                }
            }
        }
        let fine = BitRaster::build(&near, bbox, cell_deg / 4.0);
        LandMask {
            bbox,
            cell_deg,
            rows,
            cols,
            cells,
            land: near,
            fine,
        }
    }

    pub fn bbox(&self) -> BBox {
        self.bbox
    }

    /// Heap bytes held: coarse cells, the bit raster and the rings kept for exact tests.
    pub fn heap_bytes(&self) -> usize {
        self.cells.len()
            + self.fine.bits.len() * 8
            + self
                .land
                .rings
                .iter()
                .map(|r| r.points.len() * 16)
                .sum::<usize>()
    }

    /// Is the point on land? Exact at the coast, a lookup elsewhere.
    pub fn is_land(&self, p: LatLon) -> bool {
        if !self.bbox.contains(p) {
            return false;
        }
        let row =
            (((p.lat_deg - self.bbox.lat_min_deg) / self.cell_deg) as usize).min(self.rows - 1);
        let col =
            (((p.lon_deg - self.bbox.lon_min_deg) / self.cell_deg) as usize).min(self.cols - 1);
        match self.cells[row * self.cols + col] {
            Cell::Sea => false,
            Cell::Land => true,
            Cell::Coast => self.land.contains(p),
        }
    }

    /// Land at a quarter of the mask's cell: one bit lookup, exact at that raster's cell
    /// centres. For drawing, not for grounding (use [`LandMask::is_land`]).
    #[inline]
    pub fn is_land_raster(&self, p: LatLon) -> bool {
        self.fine.get(&self.bbox, p)
    }

    /// The raster's cell, degrees.
    pub fn raster_cell_deg(&self) -> f64 {
        self.fine.cell_deg
    }

    /// Could any point of `b` be land? False only when every mask cell it touches is open sea.
    pub fn may_have_land(&self, b: &BBox) -> bool {
        let lo_r = (b.lat_min_deg - self.bbox.lat_min_deg) / self.cell_deg;
        let hi_r = (b.lat_max_deg - self.bbox.lat_min_deg) / self.cell_deg;
        let lo_c = (b.lon_min_deg - self.bbox.lon_min_deg) / self.cell_deg;
        let hi_c = (b.lon_max_deg - self.bbox.lon_min_deg) / self.cell_deg;
        if hi_r < 0.0 || hi_c < 0.0 || lo_r >= self.rows as f64 || lo_c >= self.cols as f64 {
            return false;
        }
        let r0 = lo_r.max(0.0) as usize;
        let r1 = (hi_r as usize).min(self.rows - 1);
        let c0 = lo_c.max(0.0) as usize;
        let c1 = (hi_c as usize).min(self.cols - 1);
        (r0..=r1).any(|r| {
            self.cells[r * self.cols + c0..=r * self.cols + c1]
                .iter()
                .any(|&c| c != Cell::Sea)
        })
    }

    /// Does the great-circle leg from `a` to `b` touch land? Sampled every `step_nm`.
    pub fn leg_touches_land(&self, a: LatLon, b: LatLon, step_nm: f64) -> bool {
        // Open sea around both ends (with a margin for the great circle's bulge): no samples.
        let margin = 0.01 + a.distance_nm(b) / 60.0 * 0.01;
        let mut bb = BBox::empty();
        bb.extend(a);
        bb.extend(b);
        bb.lat_min_deg -= margin;
        bb.lat_max_deg += margin;
        bb.lon_min_deg -= margin;
        bb.lon_max_deg += margin;
        if !self.may_have_land(&bb) {
            return false;
        }
        let n = ((a.distance_nm(b) / step_nm).ceil() as usize).max(1);
        (0..=n).any(|i| self.is_land(a.interpolate(b, i as f64 / n as f64)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_land_knows_sri_lanka_and_the_sea() {
        let land = Land::embedded();
        assert!(land.contains(LatLon::new(7.5, 80.7)), "Sri Lanka interior");
        assert!(land.contains(LatLon::new(9.0, 77.5)), "Tamil Nadu");
        assert!(
            !land.contains(LatLon::new(5.5, 80.5)),
            "south of Dondra Head"
        );
        assert!(!land.contains(LatLon::new(8.0, 84.0)), "Bay of Bengal");
        assert!(!land.contains(LatLon::new(7.0, 79.7)), "off Colombo");
    }

    #[test]
    fn raster_is_exact_at_its_cell_centres_and_sea_boxes_are_known() {
        let land = Land::embedded();
        let mask = land.mask(DEFAULT_REGION, 0.02);
        let c = mask.raster_cell_deg();
        assert!((c - 0.005).abs() < 1e-12);
        // Sweep a band across Sri Lanka and the Indian coast, where most cells are coast.
        let (mut n, mut land_n) = (0, 0);
        for r in (600..1600).step_by(3) {
            for col in (0..2400).step_by(7) {
                let p = LatLon::new(2.0 + (r as f64 + 0.5) * c, 76.0 + (col as f64 + 0.5) * c);
                let exact = land.contains(p);
                assert_eq!(mask.is_land_raster(p), exact, "{p:?}");
                n += 1;
                land_n += exact as usize;
            }
        }
        assert!(
            n > 100_000 && land_n > 5_000,
            "{n} points, {land_n} on land"
        );
        let b = |la0, la1, lo0, lo1| BBox {
            lat_min_deg: la0,
            lat_max_deg: la1,
            lon_min_deg: lo0,
            lon_max_deg: lo1,
        };
        assert!(!mask.may_have_land(&b(4.0, 4.2, 84.0, 84.2)), "open sea");
        assert!(
            mask.may_have_land(&b(7.4, 7.5, 80.6, 80.7)),
            "inland Sri Lanka"
        );
        assert!(
            mask.may_have_land(&b(6.0, 6.2, 80.0, 80.3)),
            "the south-west coast"
        );
        assert!(
            !mask.may_have_land(&b(20.0, 21.0, 84.0, 85.0)),
            "outside the mask"
        );
    }

    #[test]
    fn mask_agrees_with_exact_test() {
        let land = Land::embedded();
        let mask = land.mask(DEFAULT_REGION, 0.02);
        let mut n = 0;
        for i in 0..400 {
            for j in 0..300 {
                let p = LatLon::new(2.0 + i as f64 * 0.02003, 76.0 + j as f64 * 0.04001);
                assert_eq!(mask.is_land(p), land.contains(p), "{p:?}");
                n += 1;
            }
        }
        assert_eq!(n, 120_000);
        assert!(mask.leg_touches_land(LatLon::new(6.5, 77.0), LatLon::new(8.5, 84.5), 1.0));
        assert!(!mask.leg_touches_land(LatLon::new(5.6, 78.5), LatLon::new(5.6, 82.2), 1.0));
    }
}
