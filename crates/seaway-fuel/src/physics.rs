//! A fuel model from physics alone, behind the same [`FuelModel`] trait as the learned ones: the
//! admiralty (cubic) law on speed through water around the ship type's EU MRV median, scaled by
//! GT^(2/3), plus the auxiliary load. The environment uses it when no trained model is given.

use crate::features::FuelInput;
use crate::models::FuelModel;

#[derive(Debug, Clone, Copy, Default)]
pub struct AdmiraltyFuel;

impl AdmiraltyFuel {
    pub fn rate_mt_per_h(x: &FuelInput) -> f64 {
        let f = x.ship_type.figures();
        let at_sea = f.mrv_fuel_t_per_h_at_sea * (1.0 - f.mrv_berth_share);
        let v_ref =
            (f.mrv_speed_kn * f.mrv_fuel_t_per_h_at_sea * 1000.0 / f.mrv_fuel_kg_per_nm).sqrt();
        let scale = (x.gt / f.gt).powf(2.0 / 3.0);
        let main = at_sea * (1.0 - f.aux_share) * scale * (x.stw_kn.max(0.0) / v_ref).powi(3);
        let aux = at_sea * f.aux_share * (x.gt / f.gt).powf(0.7);
        main + aux
    }
}

impl FuelModel for AdmiraltyFuel {
    fn predict_one(&self, x: &FuelInput) -> f64 {
        Self::rate_mt_per_h(x)
    }
}
