//! The own ship's motion for one step (docs/design/spec.md section 5): heading += Δψ; velocity over ground
//! = speed through water along the heading + the current; the position advances along the rhumb
//! line of that velocity for Δt. COG and SOG follow from the velocity.

use crate::currents::Current;
use seaway_core::geo::{normalize_deg, LatLon, MS_PER_KN};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OwnShipState {
    pub pos: LatLon,
    /// True heading, compass degrees.
    pub heading_deg: f64,
    /// Speed through water, kn.
    pub stw_kn: f64,
    pub sog_kn: f64,
    pub cog_deg: f64,
}

/// Applies `[Δψ, v]` (already clipped to the action space) under `current` for `dt_s` seconds.
pub fn advance(
    s: &OwnShipState,
    dpsi_deg: f64,
    stw_kn: f64,
    current: Current,
    dt_s: f64,
) -> OwnShipState {
    let heading = normalize_deg(s.heading_deg + dpsi_deg);
    let h = heading.to_radians();
    let east = stw_kn * h.sin() + current.u_ms / MS_PER_KN;
    let north = stw_kn * h.cos() + current.v_ms / MS_PER_KN;
    let sog = east.hypot(north);
    let cog = if sog > 1e-9 {
        normalize_deg(east.atan2(north).to_degrees())
    } else {
        heading
    };
    let pos = s.pos.rhumb_destination(cog, sog * dt_s / 3600.0);
    OwnShipState {
        pos,
        heading_deg: heading,
        stw_kn,
        sog_kn: sog,
        cog_deg: cog,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn start() -> OwnShipState {
        OwnShipState {
            pos: LatLon::new(5.6, 78.5),
            heading_deg: 80.0,
            stw_kn: 12.0,
            sog_kn: 12.0,
            cog_deg: 80.0,
        }
    }

    #[test]
    fn still_water_turn_and_sail() {
        // Turn 10° to 090 and sail 10 min at 12 kn: 2 nm due east, latitude unchanged.
        let s = advance(&start(), 10.0, 12.0, Current::default(), 600.0);
        assert_eq!(s.heading_deg, 90.0);
        assert!((s.sog_kn - 12.0).abs() < 1e-12 && (s.cog_deg - 90.0).abs() < 1e-9);
        assert!((s.pos.lat_deg - 5.6).abs() < 1e-12);
        assert!((start().pos.distance_nm(s.pos) - 2.0).abs() < 1e-6);
    }

    #[test]
    fn a_head_current_slows_and_a_cross_current_sets() {
        // Heading east at 12 kn into a 1 kn westward current: 11 kn over ground.
        let west = Current {
            u_ms: -MS_PER_KN,
            v_ms: 0.0,
        };
        let s = advance(
            &OwnShipState {
                heading_deg: 90.0,
                ..start()
            },
            0.0,
            12.0,
            west,
            600.0,
        );
        assert!((s.sog_kn - 11.0).abs() < 1e-9);
        // A 1 kn northward current on an eastward heading: SOG √145, COG 90 − atan(1/12).
        let north = Current {
            u_ms: 0.0,
            v_ms: MS_PER_KN,
        };
        let s = advance(
            &OwnShipState {
                heading_deg: 90.0,
                ..start()
            },
            0.0,
            12.0,
            north,
            3600.0,
        );
        assert!((s.sog_kn - 145f64.sqrt()).abs() < 1e-9);
        assert!((s.cog_deg - (90.0 - (1.0f64 / 12.0).atan().to_degrees())).abs() < 1e-9);
        assert!((start().pos.distance_nm(s.pos) - 145f64.sqrt()).abs() < 1e-3);
    }
}
