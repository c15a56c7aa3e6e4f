//! The paper's twelve ship types and the public figures the generator is calibrated on.

use serde::{Deserialize, Serialize};

/// Ship types of the fuel model: the twelve largest groups of the EU MRV reports (one-hot
/// encoded as the paper's 12 ship-type features).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FuelShipType {
    BulkCarrier,
    OilTanker,
    ContainerShip,
    ChemicalTanker,
    GeneralCargo,
    VehicleCarrier,
    RoPax,
    GasCarrier,
    RoRo,
    LngCarrier,
    Passenger,
    RefrigeratedCargo,
}

/// Figures per type. `mrv_*`: medians over the ships of EU MRV (THETIS-MRV) 2018 with more
/// than 100 h at sea (`data/fuel/eu_mrv_2018_per_ship.csv`; "Source: EMSA
/// THETIS-MRV, EU MRV public data"): fuel per nautical mile (kg), fuel per hour at sea (t,
/// annual fuel over annual hours at sea), average speed (kn), and the share of CO2 emitted at
/// berth. `gt`, `loa_m`, `beam_m`: a typical ship of the type (engineering estimates from
/// common designs, not from the MRV file, which has no dimensions).
#[derive(Debug, Clone, Copy)]
pub struct TypeFigures {
    pub ship_type: FuelShipType,
    pub mrv_label: &'static str,
    pub mrv_ships: u32,
    pub mrv_fuel_kg_per_nm: f64,
    pub mrv_fuel_t_per_h_at_sea: f64,
    pub mrv_speed_kn: f64,
    pub mrv_berth_share: f64,
    pub gt: f64,
    pub loa_m: f64,
    pub beam_m: f64,
    /// Auxiliary engines' share of fuel at sea (hotel and cargo load).
    pub aux_share: f64,
}

const fn fig(
    ship_type: FuelShipType,
    mrv_label: &'static str,
    row: (u32, f64, f64, f64, f64),
    gt: f64,
    loa_m: f64,
    beam_m: f64,
    aux_share: f64,
) -> TypeFigures {
    TypeFigures {
        ship_type,
        mrv_label,
        mrv_ships: row.0,
        mrv_fuel_kg_per_nm: row.1,
        mrv_fuel_t_per_h_at_sea: row.2,
        mrv_speed_kn: row.3,
        mrv_berth_share: row.4,
        gt,
        loa_m,
        beam_m,
        aux_share,
    }
}

use FuelShipType::*;

/// The table, in one-hot order.
pub const TYPES: [TypeFigures; 12] = [
    fig(
        BulkCarrier,
        "Bulk carrier",
        (3460, 92.3, 0.940, 10.41, 0.038),
        32_000.0,
        190.0,
        32.0,
        0.08,
    ),
    fig(
        OilTanker,
        "Oil tanker",
        (1811, 139.5, 1.255, 9.74, 0.082),
        42_000.0,
        228.0,
        32.0,
        0.10,
    ),
    fig(
        ContainerShip,
        "Container ship",
        (1727, 180.4, 2.467, 13.74, 0.035),
        40_000.0,
        240.0,
        32.0,
        0.12,
    ),
    fig(
        ChemicalTanker,
        "Chemical tanker",
        (1318, 90.1, 0.873, 10.08, 0.078),
        12_000.0,
        145.0,
        23.0,
        0.10,
    ),
    fig(
        GeneralCargo,
        "General cargo ship",
        (1150, 59.0, 0.546, 9.83, 0.041),
        5_000.0,
        110.0,
        17.0,
        0.08,
    ),
    fig(
        VehicleCarrier,
        "Vehicle carrier",
        (441, 104.2, 1.531, 14.67, 0.034),
        55_000.0,
        200.0,
        32.0,
        0.10,
    ),
    fig(
        RoPax,
        "Ro-pax ship",
        (374, 158.3, 2.727, 16.01, 0.075),
        30_000.0,
        190.0,
        28.0,
        0.18,
    ),
    fig(
        GasCarrier,
        "Gas carrier",
        (305, 87.4, 0.948, 10.47, 0.053),
        20_000.0,
        170.0,
        28.0,
        0.12,
    ),
    fig(
        RoRo,
        "Ro-ro ship",
        (271, 107.2, 1.556, 14.62, 0.048),
        25_000.0,
        190.0,
        27.0,
        0.10,
    ),
    fig(
        LngCarrier,
        "LNG carrier",
        (209, 315.9, 4.353, 13.71, 0.019),
        100_000.0,
        290.0,
        46.0,
        0.10,
    ),
    fig(
        Passenger,
        "Passenger ship",
        (154, 261.1, 2.653, 11.65, 0.111),
        60_000.0,
        250.0,
        32.0,
        0.35,
    ),
    fig(
        RefrigeratedCargo,
        "Refrigerated cargo carrier",
        (140, 86.7, 1.232, 15.32, 0.027),
        8_000.0,
        140.0,
        21.0,
        0.25,
    ),
];

impl FuelShipType {
    pub const ALL: [FuelShipType; 12] = [
        BulkCarrier,
        OilTanker,
        ContainerShip,
        ChemicalTanker,
        GeneralCargo,
        VehicleCarrier,
        RoPax,
        GasCarrier,
        RoRo,
        LngCarrier,
        Passenger,
        RefrigeratedCargo,
    ];

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn figures(self) -> &'static TypeFigures {
        &TYPES[self.index()]
    }

    /// The CSV name (`bulk_carrier`, …).
    pub fn name(self) -> &'static str {
        match self {
            BulkCarrier => "bulk_carrier",
            OilTanker => "oil_tanker",
            ContainerShip => "container_ship",
            ChemicalTanker => "chemical_tanker",
            GeneralCargo => "general_cargo",
            VehicleCarrier => "vehicle_carrier",
            RoPax => "ro_pax",
            GasCarrier => "gas_carrier",
            RoRo => "ro_ro",
            LngCarrier => "lng_carrier",
            Passenger => "passenger",
            RefrigeratedCargo => "refrigerated_cargo",
        }
    }

    /// From the CSV name or the EU MRV label (case-insensitive).
    pub fn parse(s: &str) -> Option<FuelShipType> {
        let s = s.trim();
        FuelShipType::ALL.into_iter().find(|t| {
            t.name().eq_ignore_ascii_case(s) || t.figures().mrv_label.eq_ignore_ascii_case(s)
        })
    }
}

/// IMO carbon factors (t CO2 per t fuel; MEPC.308(73)): HFO 3.114, LFO 3.151, MDO/MGO 3.206.
pub const CO2_PER_T_HFO: f64 = 3.114;
pub const CO2_PER_T_LFO: f64 = 3.151;
pub const CO2_PER_T_MGO: f64 = 3.206;
