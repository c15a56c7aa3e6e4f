//! Collision risk: DCPA and TCPA between two ships, the safe distance, the paper's safety term
//! (eq. 14–16) and the COLREGs encounter type of a close-quarters situation.
//!
//! Positions are projected onto a local flat plane around the own ship (east and north in
//! nautical miles); within the 10 nm observation window the error is far below a metre.

use seaway_core::geo::{angle_diff_deg, LatLon};

/// A ship as the safety term sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShipKinematics {
    pub pos: LatLon,
    pub sog_kn: f64,
    /// Course over ground, compass degrees.
    pub cog_deg: f64,
    pub loa_m: f64,
    pub beam_m: f64,
}

impl ShipKinematics {
    /// East and north velocity over ground, kn.
    pub fn velocity_kn(&self) -> (f64, f64) {
        let c = self.cog_deg.to_radians();
        (self.sog_kn * c.sin(), self.sog_kn * c.cos())
    }
}

/// Closest point of approach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cpa {
    /// Distance at the closest point of approach, nm.
    pub dcpa_nm: f64,
    /// Time to it, minutes (negative: it lies in the past, the ships are diverging).
    pub tcpa_min: f64,
    /// Distance now, nm.
    pub range_nm: f64,
}

/// East and north offsets of `p` from `origin`, nm.
pub fn local_nm(origin: LatLon, p: LatLon) -> (f64, f64) {
    let lat_mid = ((origin.lat_deg + p.lat_deg) / 2.0).to_radians();
    let nm_per_deg = seaway_core::geo::EARTH_RADIUS_NM.to_radians();
    (
        seaway_core::geo::angle_diff_deg(origin.lon_deg, p.lon_deg) * nm_per_deg * lat_mid.cos(),
        (p.lat_deg - origin.lat_deg) * nm_per_deg,
    )
}

pub fn cpa(own: &ShipKinematics, target: &ShipKinematics) -> Cpa {
    let (rx, ry) = local_nm(own.pos, target.pos);
    let (ox, oy) = own.velocity_kn();
    let (tx, ty) = target.velocity_kn();
    let (vx, vy) = (tx - ox, ty - oy);
    let v2 = vx * vx + vy * vy;
    let range = rx.hypot(ry);
    if v2 < 1e-12 {
        return Cpa {
            dcpa_nm: range,
            tcpa_min: 0.0,
            range_nm: range,
        };
    }
    let t_h = -(rx * vx + ry * vy) / v2;
    Cpa {
        dcpa_nm: (rx + vx * t_h).hypot(ry + vy * t_h),
        tcpa_min: t_h * 60.0,
        range_nm: range,
    }
}

/// Safe distance (nm): `max(τ (L_s + B_s + L_t + B_t) / (2 · 1852), floor)`, lengths in metres.
pub fn safe_distance_nm(
    own: &ShipKinematics,
    target: &ShipKinematics,
    tau: f64,
    floor_nm: f64,
) -> f64 {
    (tau * (own.loa_m + own.beam_m + target.loa_m + target.beam_m) / (2.0 * 1852.0)).max(floor_nm)
}

/// One target's risk in [0, 1]: `clip(1 − DCPA/d_safe) · clip(1 − |TCPA|/t_max)`.
pub fn risk(c: &Cpa, d_safe_nm: f64, t_max_min: f64) -> f64 {
    (1.0 - c.dcpa_nm / d_safe_nm).clamp(0.0, 1.0)
        * (1.0 - c.tcpa_min.abs() / t_max_min).clamp(0.0, 1.0)
}

/// COLREGs encounter types (rules 13–15).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Encounter {
    HeadOn,
    Crossing,
    Overtaking,
}

/// The encounter type seen from the own ship: head-on when the courses are reciprocal within
/// 15° and the target is within 15° of ahead; overtaking when the courses differ by less than
/// 67.5° and one ship comes up from more than 22.5° abaft the other's beam; crossing otherwise.
pub fn encounter(own: &ShipKinematics, target: &ShipKinematics) -> Encounter {
    let course_diff = angle_diff_deg(own.cog_deg, target.cog_deg).abs();
    let bearing = own.pos.bearing_deg(target.pos);
    let rel = angle_diff_deg(own.cog_deg, bearing).abs(); // target's relative bearing from own
    let rel_from_target = angle_diff_deg(target.cog_deg, target.pos.bearing_deg(own.pos)).abs();
    if (180.0 - course_diff) < 15.0 && rel < 15.0 {
        Encounter::HeadOn
    } else if course_diff < 67.5 && (rel > 112.5 || rel_from_target > 112.5) {
        Encounter::Overtaking
    } else {
        Encounter::Crossing
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ship(lat: f64, lon: f64, sog: f64, cog: f64) -> ShipKinematics {
        ShipKinematics {
            pos: LatLon::new(lat, lon),
            sog_kn: sog,
            cog_deg: cog,
            loa_m: 190.0,
            beam_m: 32.0,
        }
    }

    /// One nautical mile of latitude in degrees, and of longitude at the equator.
    const NM: f64 = 1.0 / 60.040;

    #[test]
    fn head_on_meets_at_half_the_range() {
        // 6 nm apart on the equator, meeting at 10 + 10 kn: CPA 0 nm after 18 min.
        let own = ship(0.0, 0.0, 10.0, 90.0);
        let tgt = ship(0.0, 6.0 * NM, 10.0, 270.0);
        let c = cpa(&own, &tgt);
        assert!(c.dcpa_nm < 1e-6);
        assert!((c.tcpa_min - 18.0).abs() < 0.05, "{}", c.tcpa_min);
        assert_eq!(encounter(&own, &tgt), Encounter::HeadOn);
    }

    #[test]
    fn crossing_from_starboard() {
        // Target 4 nm east, 4 nm south, steaming north at 12 kn; own east at 12 kn: they meet
        // at (4, 0) after 20 min.
        let own = ship(0.0, 0.0, 12.0, 90.0);
        let tgt = ship(-4.0 * NM, 4.0 * NM, 12.0, 0.0);
        let c = cpa(&own, &tgt);
        assert!(c.dcpa_nm < 0.01, "{}", c.dcpa_nm);
        assert!((c.tcpa_min - 20.0).abs() < 0.1, "{}", c.tcpa_min);
        assert_eq!(encounter(&own, &tgt), Encounter::Crossing);
    }

    #[test]
    fn overtaking_slower_ship_ahead_with_offset() {
        // Target 2 nm ahead, 0.5 nm to port, same course, 6 kn slower: CPA 0.5 nm after 20 min.
        let own = ship(0.0, 0.0, 14.0, 0.0);
        let tgt = ship(2.0 * NM, -0.5 * NM, 8.0, 0.0);
        let c = cpa(&own, &tgt);
        assert!((c.dcpa_nm - 0.5).abs() < 1e-3, "{}", c.dcpa_nm);
        assert!((c.tcpa_min - 20.0).abs() < 0.05, "{}", c.tcpa_min);
        assert_eq!(encounter(&own, &tgt), Encounter::Overtaking);
    }

    #[test]
    fn diverging_ships_have_negative_tcpa() {
        // Target 3 nm east, the two steaming apart at 10 + 10 kn: they passed 9 min ago.
        let own = ship(0.0, 0.0, 10.0, 270.0);
        let tgt = ship(0.0, 3.0 * NM, 10.0, 90.0);
        let c = cpa(&own, &tgt);
        assert!((c.tcpa_min + 9.0).abs() < 0.05, "{}", c.tcpa_min);
        assert!(c.dcpa_nm < 1e-6);
        // The paper's term takes |TCPA|: recently passed ships still count.
        assert!((risk(&c, 1.0, 15.0) - (1.0 - 9.0 / 15.0)).abs() < 1e-4);
    }

    #[test]
    fn safe_distance_and_risk() {
        let a = ship(0.0, 0.0, 10.0, 0.0);
        let b = ShipKinematics {
            loa_m: 300.0,
            beam_m: 48.0,
            ..a
        };
        // τ = 4: 4 · (190 + 32 + 300 + 48) / 3704 = 0.6156 nm.
        assert!((safe_distance_nm(&a, &b, 4.0, 0.5) - 4.0 * 570.0 / 3704.0).abs() < 1e-12);
        let small = ShipKinematics {
            loa_m: 20.0,
            beam_m: 6.0,
            ..a
        };
        assert_eq!(safe_distance_nm(&small, &small, 4.0, 0.5), 0.5, "the floor");
        let c = Cpa {
            dcpa_nm: 0.25,
            tcpa_min: 5.0,
            range_nm: 2.0,
        };
        assert!((risk(&c, 0.5, 15.0) - 0.5 * (2.0 / 3.0)).abs() < 1e-12);
        assert_eq!(risk(&Cpa { dcpa_nm: 0.6, ..c }, 0.5, 15.0), 0.0);
        assert_eq!(
            risk(
                &Cpa {
                    tcpa_min: 20.0,
                    ..c
                },
                0.5,
                15.0
            ),
            0.0
        );
    }
}
