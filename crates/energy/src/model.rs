//! The field robot's physics model (method.md §3).

use std::collections::BTreeMap;

use terrawatt_terrain::{ClassId, Grid, TerrainMap};

use crate::{EnergyError, EnergyGrid, STANDARD_GRAVITY_M_PER_S2};

/// A wheeled robot's energy model: mass, drivetrain efficiency and a rolling-resistance
/// coefficient per terrain class.
///
/// Flat ground costs `e_T = m·g·μ_T/η` J/m. On a slope of angle `θ` a move of slope length `ℓ`
/// costs `m·g·(μ_T cos θ + sin θ)·ℓ/η = e_T·d + m·g·Δh/η` (with `d = ℓ cos θ` the horizontal
/// distance and `Δh = ℓ sin θ`), clamped at 0: the drivetrain recovers nothing downhill.
///
/// This is the *robot's* physics (used to generate ground truth and telemetry). The planner's
/// graph uses method.md §2 ([`crate::slope_move_energy_j`]), whose gravity term `m·g·Δh` has no
/// `1/η`: the planner models the gravity work itself, the robot pays it through its drivetrain.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    mass_kg: f64,
    drivetrain_efficiency: f64,
    rolling_resistance: BTreeMap<ClassId, f64>,
}

impl RobotModel {
    /// A model; mass must be positive, efficiency in `(0, 1]`, every `μ` finite and `>= 0`.
    pub fn new(
        mass_kg: f64,
        drivetrain_efficiency: f64,
        rolling_resistance: impl IntoIterator<Item = (ClassId, f64)>,
    ) -> Result<Self, EnergyError> {
        if !(mass_kg.is_finite() && mass_kg > 0.0) {
            return Err(EnergyError::BadParameter { field: "mass_kg", what: "positive and finite", value: mass_kg });
        }
        if !(drivetrain_efficiency > 0.0 && drivetrain_efficiency <= 1.0) {
            return Err(EnergyError::BadParameter {
                field: "drivetrain_efficiency",
                what: "in (0, 1]",
                value: drivetrain_efficiency,
            });
        }
        let rolling_resistance: BTreeMap<_, _> = rolling_resistance.into_iter().collect();
        if let Some(&mu) = rolling_resistance.values().find(|mu| !(mu.is_finite() && **mu >= 0.0)) {
            return Err(EnergyError::BadParameter { field: "rolling_resistance", what: "finite and >= 0", value: mu });
        }
        Ok(Self { mass_kg, drivetrain_efficiency, rolling_resistance })
    }

    /// Mass, kg.
    pub fn mass_kg(&self) -> f64 {
        self.mass_kg
    }

    /// Drivetrain efficiency `η`, in `(0, 1]`.
    pub fn drivetrain_efficiency(&self) -> f64 {
        self.drivetrain_efficiency
    }

    /// Rolling resistance `μ` of a class, if the model knows it.
    pub fn rolling_resistance(&self, class: ClassId) -> Option<f64> {
        self.rolling_resistance.get(&class).copied()
    }

    /// Flat-ground cost of a class, `m·g·μ/η` J/m.
    pub fn flat_cost_j_per_m(&self, class: ClassId) -> Result<f64, EnergyError> {
        let mu = self.rolling_resistance(class).ok_or(EnergyError::UnknownClass(class))?;
        Ok(self.mass_kg * STANDARD_GRAVITY_M_PER_S2 * mu / self.drivetrain_efficiency)
    }

    /// Energy in J to drive `d_m` horizontally on `class` while climbing `dh_m` (negative
    /// downhill): `m·g·(μ cos θ + sin θ)·ℓ/η`, clamped at 0.
    pub fn slope_energy_j(&self, class: ClassId, d_m: f64, dh_m: f64) -> Result<f64, EnergyError> {
        let mu = self.rolling_resistance(class).ok_or(EnergyError::UnknownClass(class))?;
        let slope_length_m = d_m.hypot(dh_m);
        if slope_length_m == 0.0 {
            return Ok(0.0);
        }
        let (sin, cos) = (dh_m / slope_length_m, d_m / slope_length_m);
        let work = self.mass_kg * STANDARD_GRAVITY_M_PER_S2 * (mu * cos + sin) * slope_length_m;
        Ok((work / self.drivetrain_efficiency).max(0.0))
    }

    /// The flat-ground energy grid of a map: `m·g·μ/η` per cell from its class, `inf` on the
    /// map's impassable classes. Fails if a passable class has no rolling resistance.
    pub fn energy_grid(&self, map: &TerrainMap) -> Result<EnergyGrid, EnergyError> {
        let mut costs = Vec::with_capacity(map.classes().len());
        for &class in map.classes().as_slice() {
            costs.push(if map.impassable_classes().contains(&class) {
                f64::INFINITY
            } else {
                self.flat_cost_j_per_m(class)?
            });
        }
        EnergyGrid::new(Grid::from_vec(map.width(), map.height(), costs)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::relative_eq;

    fn rover() -> RobotModel {
        // A small skid-steer rover: 20 kg, η = 0.7; μ chosen so concrete ≈ 40 J/m, grass ≈ 60 J/m
        // (the paper's field numbers).
        RobotModel::new(20.0, 0.7, [(ClassId(0), 0.1428), (ClassId(1), 0.2142)]).unwrap()
    }

    #[test]
    fn flat_costs_match_the_papers_scale() {
        let m = rover();
        let concrete = m.flat_cost_j_per_m(ClassId(0)).unwrap();
        let grass = m.flat_cost_j_per_m(ClassId(1)).unwrap();
        assert!((39.0..41.0).contains(&concrete), "{concrete}");
        assert!((50.0..70.0).contains(&grass), "{grass}");
        assert!(matches!(m.flat_cost_j_per_m(ClassId(9)), Err(EnergyError::UnknownClass(ClassId(9)))));
    }

    #[test]
    fn slope_equals_flat_plus_gravity_over_efficiency() {
        let m = rover();
        let e = m.flat_cost_j_per_m(ClassId(1)).unwrap();
        let (d, dh) = (1.0, 0.2);
        let got = m.slope_energy_j(ClassId(1), d, dh).unwrap();
        let want = e * d + m.mass_kg() * STANDARD_GRAVITY_M_PER_S2 * dh / m.drivetrain_efficiency();
        assert!(relative_eq!(got, want, epsilon = 1e-9, max_relative = 1e-9), "{got} vs {want}");
        // Steep descent: rolling resistance cannot absorb gravity, clamped at 0.
        assert!(relative_eq!(
            m.slope_energy_j(ClassId(1), 1.0, -1.0).unwrap(),
            0.0,
            epsilon = 1e-9,
            max_relative = 1e-9
        ));
        assert!(relative_eq!(
            m.slope_energy_j(ClassId(1), 2.0, 0.0).unwrap(),
            2.0 * e,
            epsilon = 1e-9,
            max_relative = 1e-9
        ));
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(RobotModel::new(0.0, 0.7, []).is_err());
        assert!(RobotModel::new(10.0, 1.5, []).is_err());
        assert!(RobotModel::new(10.0, f64::NAN, []).is_err());
        assert!(RobotModel::new(10.0, 0.5, [(ClassId(0), -0.1)]).is_err());
    }

    #[test]
    fn energy_grid_of_a_map() {
        let classes = Grid::from_vec(3, 1, vec![ClassId(0), ClassId(1), ClassId(7)]).unwrap();
        let map = TerrainMap::new(classes, 1.0).unwrap().with_impassable([ClassId(7)]);
        let g = rover().energy_grid(&map).unwrap();
        assert!(g.as_slice()[2].is_infinite());
        assert!(relative_eq!(
            g.as_slice()[0],
            rover().flat_cost_j_per_m(ClassId(0)).unwrap(),
            epsilon = 1e-9,
            max_relative = 1e-9
        ));
        let map = map.clone();
        let unknown = TerrainMap::new(map.classes().clone(), 1.0).unwrap();
        assert!(matches!(rover().energy_grid(&unknown), Err(EnergyError::UnknownClass(ClassId(7)))));
    }
}
