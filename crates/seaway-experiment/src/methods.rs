//! The methods of the plan: each one's name in the report and `metrics.json`, the algorithm it
//! trains, and whether it uses the curriculum or potential-based progress.

use anyhow::Context;
use anyhow::Result;
use seaway_agents::train::Algo;

/// The rows of Table 5, in its order.
pub(crate) const ABLATION: [&str; 3] = ["crl", "crl_wo_cl", "crl_potential"];

/// A method of the plan: its name in the report and `metrics.json`, and what it trains.
pub(crate) struct Method {
    pub(crate) name: &'static str,
    pub(crate) algo: Algo,
    pub(crate) curriculum: bool,
    /// Beyond the paper: trained with potential-based progress (`reward.progress_discount` =
    /// the agent's γ), judged with the paper's reward like every other method.
    pub(crate) potential: bool,
    /// seaway's navigator: the action corrects the least-fuel plan, trained as
    /// [`seaway_agents::pilot`] says (its scenario and PPO settings).
    pub(crate) pilot: bool,
    pub(crate) label: &'static str,
}

const fn m(
    name: &'static str,
    algo: Algo,
    curriculum: bool,
    potential: bool,
    label: &'static str,
) -> Method {
    Method {
        name,
        algo,
        curriculum,
        potential,
        pilot: false,
        label,
    }
}

/// The paper's five methods, then seaway's own; the default plan has all seven.
pub(crate) const METHODS: [Method; 7] = [
    m("crl", Algo::Ppo, true, false, "CRL (PPO + curriculum)"),
    m("cl_abddqn", Algo::Abddqn, true, false, "CL-ABDDQN"),
    m("cl_a2c", Algo::A2c, true, false, "CL-A2C"),
    m("ddpg", Algo::Ddpg, false, false, "DDPG"),
    m("crl_wo_cl", Algo::Ppo, false, false, "CRL w/o CL"),
    m(
        "crl_potential",
        Algo::Ppo,
        true,
        true,
        "CRL, potential progress",
    ),
    Method {
        pilot: true,
        ..m(
            "pilot",
            Algo::Ppo,
            true,
            false,
            "Pilot (PPO correcting the least-fuel plan)",
        )
    },
];

pub(crate) fn method(name: &str) -> Result<&'static Method> {
    METHODS.iter().find(|m| m.name == name).with_context(|| {
        let names: Vec<&str> = METHODS.iter().map(|m| m.name).collect();
        format!(
            "agents.methods: `{name}` is not one of {}",
            names.join(", ")
        )
    })
}
