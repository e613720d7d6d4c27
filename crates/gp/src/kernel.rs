//! Hyperparameters and the squared-exponential kernel with a constant offset.

use crate::{GpError, Point};

/// The hyperparameters of one GP (one class, or the distance-only model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hyperparameters {
    /// Prior mean `μ`, J/m.
    pub mean: f64,
    /// Signal standard deviation `σ_f`, J/m.
    pub signal_std: f64,
    /// Length scale `σ_d`, metres.
    pub length_scale_m: f64,
    /// Constant offset standard deviation `σ_b`, J/m (0 in the paper-faithful configuration).
    pub offset_std: f64,
}

/// The largest prior mean, signal, offset and noise std accepted, J/m: `1e12` (their squares
/// and sums over thousands of measurements stay finite).
pub const MAX_STD: f64 = 1e12;
/// The shortest length scale accepted, m (`1/(2σ_d²)` stays finite).
pub const MIN_LENGTH_SCALE_M: f64 = 1e-6;
/// The longest length scale accepted, m.
pub const MAX_LENGTH_SCALE_M: f64 = 1e9;

impl Hyperparameters {
    /// Checks ranges: finite mean, `σ_f >= 0`, `σ_d > 0`, `σ_b >= 0`, all finite.
    pub fn validate(&self) -> Result<(), GpError> {
        let bad = |field, what, value| Err(GpError::BadHyperparameter { field, what, value });
        if !(self.mean.is_finite() && self.mean.abs() <= MAX_STD) {
            return bad("mean", "finite, |mean| <= 1e12", self.mean);
        }
        if !(self.signal_std.is_finite() && (0.0..=MAX_STD).contains(&self.signal_std)) {
            return bad("signal_std", "in [0, 1e12]", self.signal_std);
        }
        if !(self.length_scale_m.is_finite()
            && (MIN_LENGTH_SCALE_M..=MAX_LENGTH_SCALE_M).contains(&self.length_scale_m))
        {
            return bad("length_scale_m", "in [1e-6, 1e9] m", self.length_scale_m);
        }
        if !(self.offset_std.is_finite() && (0.0..=MAX_STD).contains(&self.offset_std)) {
            return bad("offset_std", "in [0, 1e12]", self.offset_std);
        }
        Ok(())
    }

    /// Prior variance of the latent function at any point, `σ_b² + σ_f²`.
    pub fn prior_variance(&self) -> f64 {
        self.offset_std * self.offset_std + self.signal_std * self.signal_std
    }

    /// `k(p, q) = σ_b² + σ_f² · exp(−|p − q|² / (2 σ_d²))`.
    #[inline]
    pub fn kernel(&self, p: Point, q: Point) -> f64 {
        let (dx, dy) = (p.x - q.x, p.y - q.y);
        self.offset_std * self.offset_std
            + self.signal_std * self.signal_std * exp_neg(-(dx * dx + dy * dy) * self.inv_two_l2())
    }

    /// `1 / (2 σ_d²)`.
    #[inline]
    pub(crate) fn inv_two_l2(&self) -> f64 {
        0.5 / (self.length_scale_m * self.length_scale_m)
    }
}

/// Below this argument [`exp_neg`] returns 0: `exp(−345) ≈ 1.4e-150`.
pub(crate) const EXP_FLUSH_BELOW: f64 = -345.0;

/// `exp(x)` for `x <= 0`, flushed to `0.0` below [`EXP_FLUSH_BELOW`] (values under 1.4e-150,
/// far below any tolerance: a kernel value of 1e-150·σ_f²). Bit-identical to `x.exp()` above it.
/// The flush keeps subnormal numbers out of the arithmetic: a product of two kernel factors —
/// the lattice mean multiplies an `exp` along y by one along x — is then at least 2e-300, a
/// normal number, where unflushed factors made subnormal products that slowed faer's matrix
/// product several times over; and it skips libm's slow underflow path for far-apart points.
#[inline]
pub(crate) fn exp_neg(x: f64) -> f64 {
    if x < EXP_FLUSH_BELOW { 0.0 } else { x.exp() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gp_too_large_for_any_machine_is_refused_before_allocating() {
        let mut g =
            crate::Gp::new(Hyperparameters { mean: 0.0, signal_std: 1.0, length_scale_m: 1.0, offset_std: 0.0 }, 1.0)
                .unwrap();
        let n = crate::MAX_MEASUREMENTS + 1;
        let e = g.add(&vec![crate::Point::origin(); n], &vec![1.0; n]).unwrap_err();
        assert_eq!(e, crate::GpError::TooLarge { n, max: crate::MAX_MEASUREMENTS });
        assert_eq!(g.len(), 0);
    }

    #[test]
    fn exp_neg_is_exp_down_to_the_flush_and_zero_below() {
        let mut x = 0.0f64;
        while x > -2000.0 {
            let want = if x < EXP_FLUSH_BELOW { 0.0 } else { x.exp() };
            assert_eq!(exp_neg(x).to_bits(), want.to_bits(), "{x}");
            x -= 0.37;
        }
        assert_eq!(exp_neg(EXP_FLUSH_BELOW).to_bits(), EXP_FLUSH_BELOW.exp().to_bits());
        assert!(EXP_FLUSH_BELOW.exp() < 1.5e-150 && EXP_FLUSH_BELOW.exp() > 1e-150);
        // Two factors just above the flush multiply to a normal number.
        assert!((EXP_FLUSH_BELOW.exp() * EXP_FLUSH_BELOW.exp()).is_normal());
        for x in [-345.0001, -745.0, -746.0, -1e6, f64::NEG_INFINITY] {
            assert_eq!(exp_neg(x).to_bits(), 0f64.to_bits(), "{x}");
        }
    }
}
