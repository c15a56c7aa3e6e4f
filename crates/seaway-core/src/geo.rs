//! Geodesy on a spherical Earth. Angles named `_deg` are degrees; bearings are compass degrees
//! (0 = north, clockwise, in [0, 360)); distances are nautical miles.

use serde::{Deserialize, Serialize};

/// Mean Earth radius in nautical miles (6,371,008.8 m / 1,852 m).
pub const EARTH_RADIUS_NM: f64 = 6_371_008.8 / 1852.0;
/// Metres in one nautical mile.
pub const METRES_PER_NM: f64 = 1852.0;
/// Metres per second in one knot.
pub const MS_PER_KN: f64 = 1852.0 / 3600.0;

/// A position in decimal degrees (WGS 84 latitude north, longitude east).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LatLon {
    pub lat_deg: f64,
    pub lon_deg: f64,
}

impl LatLon {
    pub const fn new(lat_deg: f64, lon_deg: f64) -> Self {
        Self { lat_deg, lon_deg }
    }

    /// True when latitude is in [-90, 90] and longitude in [-180, 180] and both are finite.
    pub fn is_valid(&self) -> bool {
        self.lat_deg.is_finite()
            && self.lon_deg.is_finite()
            && (-90.0..=90.0).contains(&self.lat_deg)
            && (-180.0..=180.0).contains(&self.lon_deg)
    }

    /// Great-circle (haversine) distance in nautical miles.
    pub fn distance_nm(&self, other: LatLon) -> f64 {
        let (p1, p2) = (self.lat_deg.to_radians(), other.lat_deg.to_radians());
        let dp = p2 - p1;
        let dl = (other.lon_deg - self.lon_deg).to_radians();
        let a = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
        2.0 * EARTH_RADIUS_NM * a.sqrt().min(1.0).asin()
    }

    /// Initial great-circle bearing towards `other`, compass degrees in [0, 360).
    pub fn bearing_deg(&self, other: LatLon) -> f64 {
        let (p1, p2) = (self.lat_deg.to_radians(), other.lat_deg.to_radians());
        let dl = (other.lon_deg - self.lon_deg).to_radians();
        let y = dl.sin() * p2.cos();
        let x = p1.cos() * p2.sin() - p1.sin() * p2.cos() * dl.cos();
        normalize_deg(y.atan2(x).to_degrees())
    }

    /// The point a fraction `f` (0 = self, 1 = other) of the way along the great circle.
    pub fn interpolate(&self, other: LatLon, f: f64) -> LatLon {
        let d = self.distance_nm(other) / EARTH_RADIUS_NM;
        if d < 1e-12 {
            return LatLon::new(
                self.lat_deg + (other.lat_deg - self.lat_deg) * f,
                self.lon_deg + (other.lon_deg - self.lon_deg) * f,
            );
        }
        let (p1, l1) = (self.lat_deg.to_radians(), self.lon_deg.to_radians());
        let (p2, l2) = (other.lat_deg.to_radians(), other.lon_deg.to_radians());
        let a = ((1.0 - f) * d).sin() / d.sin();
        let b = (f * d).sin() / d.sin();
        let x = a * p1.cos() * l1.cos() + b * p2.cos() * l2.cos();
        let y = a * p1.cos() * l1.sin() + b * p2.cos() * l2.sin();
        let z = a * p1.sin() + b * p2.sin();
        LatLon::new(
            z.atan2((x * x + y * y).sqrt()).to_degrees(),
            y.atan2(x).to_degrees(),
        )
    }

    /// The point reached by sailing `distance_nm` on the great circle starting at `bearing_deg`.
    pub fn destination(&self, bearing_deg: f64, distance_nm: f64) -> LatLon {
        let d = distance_nm / EARTH_RADIUS_NM;
        let th = bearing_deg.to_radians();
        let (p1, l1) = (self.lat_deg.to_radians(), self.lon_deg.to_radians());
        let p2 = (p1.sin() * d.cos() + p1.cos() * d.sin() * th.cos()).asin();
        let l2 = l1 + (th.sin() * d.sin() * p1.cos()).atan2(d.cos() - p1.sin() * p2.sin());
        LatLon::new(p2.to_degrees(), normalize_lon_deg(l2.to_degrees()))
    }

    /// The point reached by sailing `distance_nm` on the rhumb line (constant compass course).
    pub fn rhumb_destination(&self, course_deg: f64, distance_nm: f64) -> LatLon {
        let d = distance_nm / EARTH_RADIUS_NM;
        let th = course_deg.to_radians();
        let p1 = self.lat_deg.to_radians();
        let dp = d * th.cos();
        let p2 = (p1 + dp).clamp(-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);
        let dpsi = ((std::f64::consts::FRAC_PI_4 + p2 / 2.0).tan()
            / (std::f64::consts::FRAC_PI_4 + p1 / 2.0).tan())
        .ln();
        // On an east-west course the stretched-latitude ratio degenerates: use cos(lat).
        let q = if dpsi.abs() > 1e-12 {
            dp / dpsi
        } else {
            p1.cos()
        };
        let dl = d * th.sin() / q;
        LatLon::new(
            p2.to_degrees(),
            normalize_lon_deg(self.lon_deg + dl.to_degrees()),
        )
    }
}

/// Wraps an angle to compass degrees in [0, 360).
pub fn normalize_deg(a: f64) -> f64 {
    let r = a.rem_euclid(360.0);
    if r >= 360.0 {
        0.0
    } else {
        r
    }
}

/// Wraps a longitude to [-180, 180).
pub fn normalize_lon_deg(lon: f64) -> f64 {
    (lon + 180.0).rem_euclid(360.0) - 180.0
}

/// Signed smallest difference `b - a` between two compass angles, in (-180, 180].
pub fn angle_diff_deg(a: f64, b: f64) -> f64 {
    let d = (b - a).rem_euclid(360.0);
    if d > 180.0 {
        d - 360.0
    } else {
        d
    }
}

/// An axis-aligned box in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BBox {
    pub lat_min_deg: f64,
    pub lat_max_deg: f64,
    pub lon_min_deg: f64,
    pub lon_max_deg: f64,
}

impl BBox {
    pub const fn new(
        lat_min_deg: f64,
        lat_max_deg: f64,
        lon_min_deg: f64,
        lon_max_deg: f64,
    ) -> Self {
        Self {
            lat_min_deg,
            lat_max_deg,
            lon_min_deg,
            lon_max_deg,
        }
    }

    /// The empty box that any `extend` replaces.
    pub fn empty() -> Self {
        Self::new(
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        )
    }

    pub fn is_empty(&self) -> bool {
        self.lat_min_deg > self.lat_max_deg
    }

    pub fn contains(&self, p: LatLon) -> bool {
        p.lat_deg >= self.lat_min_deg
            && p.lat_deg <= self.lat_max_deg
            && p.lon_deg >= self.lon_min_deg
            && p.lon_deg <= self.lon_max_deg
    }

    pub fn extend(&mut self, p: LatLon) {
        self.lat_min_deg = self.lat_min_deg.min(p.lat_deg);
        self.lat_max_deg = self.lat_max_deg.max(p.lat_deg);
        self.lon_min_deg = self.lon_min_deg.min(p.lon_deg);
        self.lon_max_deg = self.lon_max_deg.max(p.lon_deg);
    }

    pub fn intersects(&self, o: &BBox) -> bool {
        !(o.lat_min_deg > self.lat_max_deg
            || o.lat_max_deg < self.lat_min_deg
            || o.lon_min_deg > self.lon_max_deg
            || o.lon_max_deg < self.lon_min_deg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn one_degree_of_latitude_is_sixty_nm() {
        let d = LatLon::new(5.0, 80.0).distance_nm(LatLon::new(6.0, 80.0));
        assert!((d - 60.04).abs() < 0.05, "{d}");
    }

    #[test]
    fn bearings_of_the_cardinal_directions() {
        let o = LatLon::new(0.0, 0.0);
        assert!((o.bearing_deg(LatLon::new(1.0, 0.0)) - 0.0).abs() < 1e-9);
        assert!((o.bearing_deg(LatLon::new(0.0, 1.0)) - 90.0).abs() < 1e-9);
        assert!((o.bearing_deg(LatLon::new(-1.0, 0.0)) - 180.0).abs() < 1e-9);
        assert!((o.bearing_deg(LatLon::new(0.0, -1.0)) - 270.0).abs() < 1e-9);
    }

    #[test]
    fn rhumb_east_along_the_equator() {
        let p = LatLon::new(0.0, 80.0).rhumb_destination(90.0, 60.0);
        assert!(p.lat_deg.abs() < 1e-9);
        assert!(
            (p.lon_deg - 80.0 - 60.0 / (EARTH_RADIUS_NM * std::f64::consts::PI / 180.0)).abs()
                < 1e-9
        );
    }

    #[test]
    fn angle_diff_wraps() {
        assert_eq!(angle_diff_deg(350.0, 10.0), 20.0);
        assert_eq!(angle_diff_deg(10.0, 350.0), -20.0);
        assert_eq!(normalize_deg(-90.0), 270.0);
    }

    proptest! {
        #[test]
        fn interpolation_stays_on_the_great_circle(
            a in -60.0f64..60.0, b in -170.0f64..170.0, c in -60.0f64..60.0, d in -170.0f64..170.0,
            f in 0.0f64..1.0)
        {
            let p = LatLon::new(a, b);
            let q = LatLon::new(c, d);
            let m = p.interpolate(q, f);
            let total = p.distance_nm(q);
            prop_assert!((p.distance_nm(m) - f * total).abs() < 1e-6 * total.max(1.0));
            prop_assert!((m.distance_nm(q) - (1.0 - f) * total).abs() < 1e-6 * total.max(1.0));
        }

        #[test]
        fn destination_inverts_distance_and_bearing(
            a in -60.0f64..60.0, b in -170.0f64..170.0, brg in 0.0f64..360.0, dist in 0.1f64..500.0)
        {
            let p = LatLon::new(a, b);
            let q = p.destination(brg, dist);
            prop_assert!((p.distance_nm(q) - dist).abs() < 1e-6);
            prop_assert!(angle_diff_deg(p.bearing_deg(q), brg).abs() < 1e-6);
        }
    }
}
