//! A safety filter on the ship's command (beyond the paper; `action.shield_margin`).
//!
//! Before a step is sailed, the command (heading change and speed) is checked against the
//! vessels in view, each carried on its reported course and speed and on its displacement
//! over the last step: the closest the two come during the step, and the DCPA within the
//! safety term's t_max after it from the own ship's new course and speed; and during the step
//! on the reported course turned [`COURSE_WANDER_DEG`] either way. Where some vessel
//! would come within `margin` safe distances, or the command's leg would near land, the filter
//! sails instead the command of a small set (the ship's turn range in 5° steps, four speeds)
//! that is clear of land and leaves the least shortfall, the nearest to the one asked for among
//! equals. It sees what the agent sees (the frames up to the step's start), never the
//! traffic's future.
//!
//! Why (docs/notes/agents.md): the pilot's collisions and close-quarters situations in case 2
//! came from vessels that were in view for several steps while the learned correction held the
//! plan's course; a close-quarters situation is a DCPA under the safe distance by the reported
//! motion, which the filter can compute as well as the judge. A learned correction does not
//! see land, and trained with the filter one steered onto a coast: the land test covers the
//! asked command too.

/// One vessel as the filter sees it, in the own ship's local frame at the step's start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    /// East and north offset from the own ship, nm.
    pub offset_nm: (f64, f64),
    /// Reported east and north velocity over ground, kn.
    pub velocity_kn: (f64, f64),
    /// The safe distance to it, nm (`safety::safe_distance_nm`).
    pub d_safe_nm: f64,
    /// Whether only the step itself counts, not the closest approach after it.
    pub step_only: bool,
}

/// A command the filter may sail: the heading change (deg), speed through water (kn), where
/// it takes the own ship in the step (east and north offset, nm; velocity over ground after
/// it, kn), and whether its leg reaches the arrival circle (the voyage ends there: no vessel
/// after it counts).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub dpsi_deg: f64,
    pub stw_kn: f64,
    pub end_nm: (f64, f64),
    pub velocity_kn: (f64, f64),
    pub arrives: bool,
}

/// The distance from the origin to the segment `a`→`b`, nm.
fn segment_distance((ax, ay): (f64, f64), (bx, by): (f64, f64)) -> f64 {
    let (x, y) = crate::env::off_leg((bx - ax, by - ay), (-ax, -ay));
    x.hypot(y)
}

/// How far the candidate falls short of `margin` safe distances, summed over `seen`, nm: for
/// each vessel the closest approach during the step of `step_h` hours (both sailing straight)
/// and, after it (unless `step_only`), the closest within `t_max_h` hours on the candidate's
/// velocity and the vessel's. 0: every vessel stays clear.
pub fn shortfall_nm(c: &Candidate, seen: &[Seen], step_h: f64, t_max_h: f64, margin: f64) -> f64 {
    if c.arrives {
        return 0.0;
    }
    let mut short = 0.0;
    for v in seen {
        let need = margin * v.d_safe_nm;
        let (vx, vy) = v.velocity_kn;
        // Relative position at the step's start and end.
        let r0 = v.offset_nm;
        let r1 = (
            r0.0 + vx * step_h - c.end_nm.0,
            r0.1 + vy * step_h - c.end_nm.1,
        );
        let during = segment_distance(r0, r1);
        // After the step: the relative motion from r1 over the horizon.
        let w = (vx - c.velocity_kn.0, vy - c.velocity_kn.1);
        let after = segment_distance(r1, (r1.0 + w.0 * t_max_h, r1.1 + w.1 * t_max_h));
        let closest = if v.step_only {
            during
        } else {
            during.min(after)
        };
        short += (need - closest).max(0.0);
    }
    short
}

/// The filter carries each vessel's reported course turned this much either way besides the
/// course itself, deg, over the step alone (the collision is judged at its end). The embedded
/// lanes' reports wander off the vessels' motion (docs/notes/agents.md); with the report and
/// the last displacement alone, six policies trained with the plan timed to the deadline collided
/// in 3 of 360 case-1 voyages on held-out traffic, each with a vessel whose next step went 26–54°
/// off its report. Judged again with the turned courses: none, for 0.06 t more (0.12 t where
/// they count after the step too, which trained one seed of three into giving way wide).
pub const COURSE_WANDER_DEG: f64 = 15.0;

/// `velocity_kn` (east, north) turned by `deg` clockwise.
pub fn turned((east, north): (f64, f64), deg: f64) -> (f64, f64) {
    let (sin, cos) = deg.to_radians().sin_cos();
    (east * cos + north * sin, north * cos - east * sin)
}

/// Heading changes the filter tries, as fractions of the ship's turn limit (5° steps at 30°).
const TURN_STEPS: i32 = 6;

/// Speeds the filter tries beside the one asked for: this much slower and faster, kn, and the
/// ship's slowest (to wait for a vessel to pass, as at a port's approach).
const SPEED_STEP_KN: f64 = 1.5;

/// How much a knot off the asked speed counts against a turn, in turn limits: 3 kn = a full
/// turn (slowing costs time the plan's pace makes up later at a higher speed; a turn only
/// distance).
const KN_PER_TURN: f64 = 3.0;

/// The commands the filter chooses from around `(dpsi_deg, stw_kn)`: the asked one first,
/// then the turn range in steps at four speeds, each within the ship's limits; with `turns`
/// off, the asked heading change at the four speeds alone.
pub fn candidate_commands(
    dpsi_deg: f64,
    stw_kn: f64,
    max_turn_deg: f64,
    stw_range_kn: (f64, f64),
    turns: bool,
) -> Vec<(f64, f64)> {
    let mut out = vec![(dpsi_deg, stw_kn)];
    let speeds = [
        stw_kn,
        (stw_kn - SPEED_STEP_KN).max(stw_range_kn.0),
        (stw_kn + SPEED_STEP_KN).min(stw_range_kn.1),
        stw_range_kn.0,
    ];
    for (i, &v) in speeds.iter().enumerate() {
        if i > 0 && speeds[..i].iter().any(|&u| (u - v).abs() < 1e-9) {
            continue;
        }
        if !turns {
            if i > 0 {
                out.push((dpsi_deg, v));
            }
            continue;
        }
        for j in -TURN_STEPS..=TURN_STEPS {
            let d = max_turn_deg * f64::from(j) / f64::from(TURN_STEPS);
            if !(i == 0 && (d - dpsi_deg).abs() < 1e-9) {
                out.push((d, v));
            }
        }
    }
    out
}

/// The filter's choice among `candidates` (the first is the command asked for; `clear(i)` says
/// whether candidate `i` keeps off land, asked only of those that would be chosen): of those
/// clear of land, the one with the least shortfall, and among those within a metre of it the
/// nearest to the asked command (so the asked one where it is clear and leaves none), turns to
/// starboard preferred (COLREGs rules 14–15). Returns the index chosen; 0, the asked command,
/// where none is clear.
pub fn choose(
    candidates: &[Candidate],
    mut clear: impl FnMut(usize) -> bool,
    seen: &[Seen],
    step_h: f64,
    t_max_h: f64,
    margin: f64,
    max_turn_deg: f64,
) -> usize {
    let asked = candidates[0];
    let deviation = |c: &Candidate| {
        let turn = (c.dpsi_deg - asked.dpsi_deg) / max_turn_deg;
        // A hair more for port, so that equal choices go to starboard.
        turn.abs()
            + (c.stw_kn - asked.stw_kn).abs() / KN_PER_TURN
            + if turn < 0.0 { 1e-3 } else { 0.0 }
    };
    let mut best = (0usize, f64::INFINITY, f64::INFINITY);
    for (i, c) in candidates.iter().enumerate() {
        let s = shortfall_nm(c, seen, step_h, t_max_h, margin);
        let d = deviation(c);
        let better = if (s - best.1).abs() < 1.0 / 1852.0 {
            d < best.2
        } else {
            s < best.1
        };
        // The land test is the dear part: only for a candidate that would be chosen.
        if better && clear(i) {
            best = (i, s, d);
        }
    }
    best.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight(dpsi_deg: f64, stw_kn: f64, heading_deg: f64, step_h: f64) -> Candidate {
        let h = (heading_deg + dpsi_deg).to_radians();
        let v = (stw_kn * h.sin(), stw_kn * h.cos());
        Candidate {
            dpsi_deg,
            stw_kn,
            end_nm: (v.0 * step_h, v.1 * step_h),
            velocity_kn: v,
            arrives: false,
        }
    }

    #[test]
    fn a_velocity_turns_clockwise() {
        let (e, n) = turned((0.0, 10.0), 90.0);
        assert!((e - 10.0).abs() < 1e-9 && n.abs() < 1e-9, "{e} {n}");
        let (e, n) = turned((10.0, 0.0), -90.0);
        assert!(e.abs() < 1e-9 && (n - 10.0).abs() < 1e-9, "{e} {n}");
    }

    #[test]
    fn a_vessel_head_on_is_a_shortfall_and_one_abeam_going_away_is_none() {
        let step_h = 1.0 / 6.0;
        let north = straight(0.0, 12.0, 0.0, step_h);
        // 6 nm ahead, coming south at 12 kn: they meet 5 min after the step.
        let head_on = Seen {
            offset_nm: (0.0, 6.0),
            velocity_kn: (0.0, -12.0),
            d_safe_nm: 0.5,
            step_only: false,
        };
        let s = shortfall_nm(&north, &[head_on], step_h, 0.25, 2.0);
        assert!((s - 1.0).abs() < 1e-9, "{s}");
        // Over the step alone they close to 2 nm only: clear.
        let over_step = Seen {
            step_only: true,
            ..head_on
        };
        assert_eq!(shortfall_nm(&north, &[over_step], step_h, 0.25, 2.0), 0.0);
        // 3 nm to the east going east: never closer than 3 nm.
        let away = Seen {
            offset_nm: (3.0, 0.0),
            velocity_kn: (12.0, 0.0),
            d_safe_nm: 0.5,
            step_only: false,
        };
        assert_eq!(shortfall_nm(&north, &[away], step_h, 0.25, 2.0), 0.0);
    }

    #[test]
    fn the_filter_keeps_a_clear_command_and_turns_to_starboard_for_a_head_on_vessel() {
        let step_h = 1.0 / 6.0;
        let cands: Vec<Candidate> = candidate_commands(0.0, 12.0, 30.0, (6.0, 16.0), true)
            .into_iter()
            .map(|(d, v)| straight(d, v, 0.0, step_h))
            .collect();
        // Nothing in view: the asked command.
        assert_eq!(choose(&cands, |_| true, &[], step_h, 0.25, 2.0, 30.0), 0);
        // Head-on 8 nm ahead: it turns, and to starboard (a positive heading change).
        let head_on = Seen {
            offset_nm: (0.0, 8.0),
            velocity_kn: (0.0, -12.0),
            d_safe_nm: 0.5,
            step_only: false,
        };
        let i = choose(&cands, |_| true, &[head_on], step_h, 0.25, 2.0, 30.0);
        let c = cands[i];
        assert!(c.dpsi_deg > 0.0, "{c:?}");
        assert!(
            shortfall_nm(&c, &[head_on], step_h, 0.25, 2.0)
                < shortfall_nm(&cands[0], &[head_on], step_h, 0.25, 2.0)
        );
        // With the starboard side closed by land, it goes to port.
        let j = choose(
            &cands,
            |i| cands[i].dpsi_deg <= 0.0,
            &[head_on],
            step_h,
            0.25,
            2.0,
            30.0,
        );
        assert!(cands[j].dpsi_deg < 0.0, "{:?}", cands[j]);
        // Nothing in view, but the asked command closed by land: the nearest that is clear.
        let k = choose(
            &cands,
            |i| cands[i].dpsi_deg >= 10.0 - 1e-9,
            &[],
            step_h,
            0.25,
            2.0,
            30.0,
        );
        assert_eq!((cands[k].dpsi_deg, cands[k].stw_kn), (10.0, 12.0));
    }
}
