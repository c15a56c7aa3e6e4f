//! The paper's reward (eqs. 11–16) and the shrinking-threshold curriculum (eq. 12).

use serde::{Deserialize, Serialize};

/// Every constant of the reward, as the scenario file gives them (docs/design/spec.md defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    pub arrival_bonus: f64,
    /// Weight of progress `g = d_pre − d_cur` (nm).
    pub progress_weight: f64,
    /// Penalty for moving away from the destination.
    pub away_penalty: f64,
    /// Per-nm penalty on the remaining distance once past the deadline.
    pub late_per_nm: f64,
    /// `f = alpha · FCR / GT`; α chosen so that f is of order 0.1–1 per step: for the default
    /// bulk carrier (GT 32,000, about 1 t/h at 12 kn) α = 8,000 gives f ≈ 0.25.
    pub fuel_alpha: f64,
    /// Reward of a collision or grounding (terminal).
    pub casualty_penalty: f64,
    /// Beyond the paper: `Some(γ)` makes progress potential-based, `g = d_pre − γ · d_cur`
    /// (Ng, Harada and Russell 1999, with potential `−d`). Its discounted sum over a voyage is
    /// `d_0 − γ^T d_T` however fast the ship sails, so progress no longer pays for haste and
    /// the optimal policy is that of the reward without it; set γ to the agent's. `None` (the
    /// default): the paper's `g = d_pre − d_cur`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub progress_discount: Option<f64>,
    /// Beyond the paper: terms a method may train with; the judged reward has none.
    #[serde(skip_serializing_if = "Shaping::is_none")]
    pub shaping: Shaping,
}

/// Training terms beyond the paper (`[reward.shaping]`); the defaults leave the paper's reward
/// as it is, and [`RewardConfig::papers`] sets them back.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Shaping {
    /// The fuel term is `fuel_weight · f`.
    pub fuel_weight: f64,
    /// The safety term is `safety_weight · s`. The paper's `s` is a mean risk over the vessels
    /// in view, about 0.7 over a whole voyage of the least-fuel plan against some 32 of fuel
    /// term: too faint to teach giving way.
    pub safety_weight: f64,
    /// Charged per unit of the risks summed over the vessels in view (each in [0, 1], as in
    /// the paper's `s`). The paper's term is their mean, which a second, harmless vessel in
    /// view halves: a policy trained hard on it learns to seek company.
    pub risk_sum_weight: f64,
    /// Charged once for each close-quarters situation as it begins (a vessel whose DCPA falls
    /// under the safe distance within t_max; the report counts them).
    pub close_quarters_penalty: f64,
    /// Charged for every step that ends past the deadline, the arrival step included. The
    /// paper's lateness term (`late_per_nm` times the distance to go) fades as the ship nears
    /// the destination, so ten minutes late at the end cost almost nothing.
    pub late_step_penalty: f64,
    /// Charged on top of `casualty_penalty` for a collision or grounding.
    pub casualty_extra: f64,
    /// Charged per vessel that came within `near_miss_nm` during the step, times
    /// `(1 − d/near_miss_nm)²` with `d` the closest the two came while both sailed their
    /// step's legs. A collision is judged at the end of a step only, once in about seventy
    /// voyages; the near misses around it are what a policy can learn from.
    pub near_miss_weight: f64,
    /// The near-miss radius, nm.
    pub near_miss_nm: f64,
    /// Charged per step of the `plan` action mode for the heading correction the step sails,
    /// times `|Δψ| / max_turn_deg` (Δψ the heading change off the plan's command). A needless
    /// turn costs fuel only later, as distance the pace makes up over the rest of the voyage:
    /// too faint and too late to teach. A speed correction is not charged: its fuel is in the
    /// same step's fuel term. The L1 form leaves the turns where they are needed.
    pub turn_weight: f64,
}

impl Default for Shaping {
    fn default() -> Self {
        Self {
            fuel_weight: 1.0,
            safety_weight: 1.0,
            risk_sum_weight: 0.0,
            close_quarters_penalty: 0.0,
            late_step_penalty: 0.0,
            casualty_extra: 0.0,
            near_miss_weight: 0.0,
            near_miss_nm: 1.0,
            turn_weight: 0.0,
        }
    }
}

impl Shaping {
    /// No shaping: the paper's reward.
    pub fn is_none(&self) -> bool {
        *self == Shaping::default()
    }

    /// The fields by name, for validation.
    pub fn fields(&self) -> [(&'static str, f64); 9] {
        [
            ("reward.shaping.fuel_weight", self.fuel_weight),
            ("reward.shaping.safety_weight", self.safety_weight),
            ("reward.shaping.risk_sum_weight", self.risk_sum_weight),
            (
                "reward.shaping.close_quarters_penalty",
                self.close_quarters_penalty,
            ),
            ("reward.shaping.late_step_penalty", self.late_step_penalty),
            ("reward.shaping.casualty_extra", self.casualty_extra),
            ("reward.shaping.near_miss_weight", self.near_miss_weight),
            ("reward.shaping.near_miss_nm", self.near_miss_nm),
            ("reward.shaping.turn_weight", self.turn_weight),
        ]
    }
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            arrival_bonus: 30.0,
            progress_weight: 1.5,
            away_penalty: 1.0,
            late_per_nm: 0.1,
            fuel_alpha: 8_000.0,
            casualty_penalty: -30.0,
            progress_discount: None,
            shaping: Shaping::default(),
        }
    }
}

impl RewardConfig {
    /// The paper's reward with these constants: potential-based progress and the shaping
    /// terms off. Every method of a plan is judged by it.
    pub fn papers(&self) -> RewardConfig {
        RewardConfig {
            progress_discount: None,
            shaping: Shaping::default(),
            ..self.clone()
        }
    }
}

/// A discount factor γ is in (0, 1]: the agents' `--gamma` and `progress_discount` alike.
pub fn valid_discount(gamma: f64) -> bool {
    gamma > 0.0 && gamma <= 1.0
}

/// Which case of the reward applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardCase {
    Arrival,
    MovingAway,
    Late,
    Normal,
}

/// The reward of one step, cases checked in docs/design/spec.md's order: arrival, moving away, late,
/// otherwise. `fuel` is `f`, `safety` is `s`, distances in nm.
/// `d_arrive_nm` is the distance arrival is judged by: `d_cur_nm` in the paper, or the step
/// leg's closest approach to the destination (see `Episode::arrival_on_leg`).
#[allow(clippy::too_many_arguments)]
pub fn step_reward(
    cfg: &RewardConfig,
    d_pre_nm: f64,
    d_cur_nm: f64,
    d_arrive_nm: f64,
    fuel: f64,
    safety: f64,
    late: bool,
    omega_nm: f64,
) -> (f64, RewardCase) {
    let g = match cfg.progress_discount {
        None => d_pre_nm - d_cur_nm,
        Some(gamma) => d_pre_nm - gamma * d_cur_nm,
    };
    let base = cfg.progress_weight * g - fuel - safety;
    if d_arrive_nm < omega_nm {
        (cfg.arrival_bonus + base, RewardCase::Arrival)
    } else if d_cur_nm > d_pre_nm {
        (base - cfg.away_penalty, RewardCase::MovingAway)
    } else if late {
        (base - cfg.late_per_nm * d_cur_nm, RewardCase::Late)
    } else {
        (base, RewardCase::Normal)
    }
}

/// The curriculum: the arrival threshold shrinks from `omega0_nm` to `omega_final_nm` over
/// `episodes` episodes, then stays. The paper writes `(1 − e/N_e)` without the clamp, which
/// turns negative after N_e episodes; seaway clamps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Curriculum {
    pub omega0_nm: f64,
    pub omega_final_nm: f64,
    pub episodes: u64,
}

impl Default for Curriculum {
    fn default() -> Self {
        Self {
            omega0_nm: 5.0,
            omega_final_nm: 1.0,
            episodes: 500,
        }
    }
}

impl Curriculum {
    /// ω(e) for episode `e` (from 0).
    pub fn omega_nm(&self, e: u64) -> f64 {
        let f = if self.episodes == 0 {
            1.0
        } else {
            (e as f64 / self.episodes as f64).min(1.0)
        };
        self.omega0_nm * (1.0 - f) + self.omega_final_nm * f
    }

    /// No curriculum (the ablation "CRL w/o CL"): ω fixed at ω_f.
    pub fn fixed(&self) -> Curriculum {
        Curriculum {
            omega0_nm: self.omega_final_nm,
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_reward_case_by_hand() {
        let c = RewardConfig::default();
        // Arrival: 30 + 1.5 · (1.2 − 0.8) − 0.2 − 0.1 = 30.3.
        let (r, k) = step_reward(&c, 1.2, 0.8, 0.8, 0.2, 0.1, false, 1.0);
        assert_eq!(k, RewardCase::Arrival);
        assert!((r - 30.3).abs() < 1e-12);
        // Moving away: 1.5 · (10 − 10.5) − 0.2 − 0.1 − 1 = −2.05.
        let (r, k) = step_reward(&c, 10.0, 10.5, 10.5, 0.2, 0.1, true, 1.0);
        assert_eq!(
            k,
            RewardCase::MovingAway,
            "moving away is checked before late"
        );
        assert!((r + 2.05).abs() < 1e-12);
        // Late: 1.5 · 2 − 0.2 − 0 − 0.1 · 8 = 2.0.
        let (r, k) = step_reward(&c, 10.0, 8.0, 8.0, 0.2, 0.0, true, 1.0);
        assert_eq!(k, RewardCase::Late);
        assert!((r - 2.0).abs() < 1e-12);
        // Otherwise: 1.5 · 2 − 0.25 − 0.5 = 2.25.
        let (r, k) = step_reward(&c, 10.0, 8.0, 8.0, 0.25, 0.5, false, 1.0);
        assert_eq!(k, RewardCase::Normal);
        assert!((r - 2.25).abs() < 1e-12);
        // A leg that passed within ω of the destination arrives although the step ended 1.5 nm
        // past it: 30 + 1.5 · (2.2 − 1.5) − 0.2 − 0.1 = 30.75.
        let (r, k) = step_reward(&c, 2.2, 1.5, 0.4, 0.2, 0.1, false, 1.0);
        assert_eq!(k, RewardCase::Arrival);
        assert!((r - 30.75).abs() < 1e-12);
    }

    #[test]
    fn potential_based_progress_does_not_pay_for_haste() {
        let c = RewardConfig {
            progress_discount: Some(0.9),
            ..RewardConfig::default()
        };
        // One step: 1.5 · (10 − 0.9 · 8) − 0.2 = 4.0.
        let (r, k) = step_reward(&c, 10.0, 8.0, 8.0, 0.2, 0.0, false, 1.0);
        assert_eq!(k, RewardCase::Normal);
        assert!((r - 4.0).abs() < 1e-12);
        // The discounted progress of a 12 nm voyage is 1.5 · 12 whether it takes 3 or 6
        // steps; the paper's progress pays the fast voyage more.
        let voyage = |c: &RewardConfig, n: usize| {
            let d = |k: usize| 12.0 * (1.0 - k as f64 / n as f64);
            (0..n)
                .map(|k| {
                    0.9f64.powi(k as i32)
                        * step_reward(c, d(k), d(k + 1), 9.0, 0.0, 0.0, false, 0.0).0
                })
                .sum::<f64>()
        };
        assert!((voyage(&c, 3) - 18.0).abs() < 1e-9);
        assert!((voyage(&c, 6) - 18.0).abs() < 1e-9);
        let paper = RewardConfig::default();
        assert!(voyage(&paper, 3) > voyage(&paper, 6) + 1.0);
        // Left out of a scenario file, the paper's progress (and nothing in the serialised form).
        assert!(!serde_json::to_string(&paper)
            .unwrap()
            .contains("progress_discount"));
    }

    #[test]
    fn omega_shrinks_then_stays() {
        let c = Curriculum {
            omega0_nm: 5.0,
            omega_final_nm: 1.0,
            episodes: 100,
        };
        assert_eq!(c.omega_nm(0), 5.0);
        assert_eq!(c.omega_nm(50), 3.0);
        assert_eq!(c.omega_nm(100), 1.0);
        assert_eq!(
            c.omega_nm(250),
            1.0,
            "clamped, not negative as the unclamped formula gives"
        );
        assert_eq!(c.fixed().omega_nm(0), 1.0);
    }
}
