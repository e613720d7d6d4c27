//! The energy of one move between neighbouring cells (method.md §2).

/// Standard gravity, m/s².
pub const STANDARD_GRAVITY_M_PER_S2: f64 = 9.806_65;

/// Flat-ground move energy in J: the mean of the two cells' unit costs (J/m) times the
/// centre-to-centre distance `d_m`.
#[inline]
pub fn flat_move_energy_j(e_a_j_per_m: f64, e_b_j_per_m: f64, d_m: f64) -> f64 {
    0.5 * (e_a_j_per_m + e_b_j_per_m) * d_m
}

/// Move energy in J with the gravity term: `max(0, (e_a + e_b)/2 · ℓ + m·g·Δh)`,
/// `ℓ = √(d² + Δh²)`, `Δh = h_b − h_a` (positive uphill). Directed: `a → b` and `b → a` differ.
/// The clamp at 0 means no regenerative braking.
#[inline]
pub fn slope_move_energy_j(e_a_j_per_m: f64, e_b_j_per_m: f64, d_m: f64, dh_m: f64, mass_kg: f64) -> f64 {
    let slope_length_m = d_m.hypot(dh_m);
    (0.5 * (e_a_j_per_m + e_b_j_per_m) * slope_length_m + mass_kg * STANDARD_GRAVITY_M_PER_S2 * dh_m).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::relative_eq;

    #[test]
    fn flat_is_mean_cost_times_distance() {
        assert!(relative_eq!(flat_move_energy_j(40.0, 60.0, 2.0), 100.0, epsilon = 1e-9, max_relative = 1e-9));
        assert!(relative_eq!(
            flat_move_energy_j(50.0, 50.0, std::f64::consts::SQRT_2),
            50.0 * std::f64::consts::SQRT_2,
            epsilon = 1e-9,
            max_relative = 1e-9
        ));
    }

    #[test]
    fn slope_by_hand() {
        // 3-4-5 triangle: d = 4 m, Δh = 3 m, ℓ = 5 m; e = 10 J/m on both cells; m = 2 kg.
        let g = STANDARD_GRAVITY_M_PER_S2;
        let up = slope_move_energy_j(10.0, 10.0, 4.0, 3.0, 2.0);
        assert!(relative_eq!(up, 50.0 + 2.0 * g * 3.0, epsilon = 1e-9, max_relative = 1e-9), "{up}");
        // Downhill the gravity term is −58.84 J > 50 J of rolling: clamped to 0.
        let down = slope_move_energy_j(10.0, 10.0, 4.0, -3.0, 2.0);
        assert!(relative_eq!(down, 0.0, epsilon = 1e-9, max_relative = 1e-9), "{down}");
        // A gentle descent where the clamp does not bite: 50 − 2·g·0.5 = 40.19 J (ℓ from Δh = 0.5).
        let gentle = slope_move_energy_j(10.0, 10.0, 4.0, -0.5, 2.0);
        assert!(
            relative_eq!(gentle, 10.0 * 4.0f64.hypot(0.5) - 2.0 * g * 0.5, epsilon = 1e-9, max_relative = 1e-9),
            "{gentle}"
        );
        // Flat: reduces to the flat formula.
        assert!(relative_eq!(
            slope_move_energy_j(10.0, 30.0, 4.0, 0.0, 2.0),
            flat_move_energy_j(10.0, 30.0, 4.0),
            epsilon = 1e-9,
            max_relative = 1e-9
        ));
    }
}
