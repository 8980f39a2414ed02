//! A running estimate of the time-step (discretisation) error of D^α, kept apart from the
//! kernel error so a run can say which of the two limits its accuracy.
//!
//! The L2 scheme replaces x by piecewise quadratics; what it misses is the cubic term.
//! With e = x − p (zero at every node) and integration by parts on each piece,
//!
//! ```text
//! error(t) = ∫ k(t−s) e'(s) ds = −α/Γ(1−α) Σ_pieces ∫ e(s) (t−s)^(−α−1) ds.
//! ```
//!
//! On the last stretch [t_{n−1}, t] (quadratic through t_{n−1}, t_n, t),
//! e ≈ c (s−t_{n−1})(s−t_n)(s−t) with c = x'''/6, which gives c α/Γ(1−α) P(τa, τb),
//! τa = t − t_{n−1}, τb = t − t_n,
//! P = τa^(1−α) [τa τb/(1−α) − (τa+τb) τa/(2−α) + τa²/(3−α)]. Each older piece of length h
//! has ∫ e = c h⁴/4 of one sign, so the history adds about
//! c (h³/4) (τa^(−α) − (t−t0)^(−α))/Γ(1−α), of the opposite sign. The estimate is
//! |c|/Γ(1−α) [α P + (h³/4)(τa^(−α) − (t−t0)^(−α))]: the sum of the two sizes, so it cannot
//! vanish by a cancellation that a varying x''' would undo. Measured against exact
//! Caputo derivatives (tests): 1.01–1.26 times the true error on t³ and 0.99–2.0 times it
//! on a quintic, for α = 0.3, 0.5, 0.8 and 40–320 steps, with the scheme's order 3 − α.
//!
//! c is the third divided difference through t_{n−2}, t_{n−1}, t_n, t, read off the
//! operator: evaluate(t, x) − evaluate_extrapolated(t) = w(t)·(x − x̂) by affinity, x̂ the
//! quadratic extrapolation, and x − x̂ = c (t−t_{n−2})(t−t_{n−1})(t−t_n).
//! The first two steps are skipped (no cubic can be formed yet). Costs two extra
//! evaluations per accepted step, none per stage.

use super::{FractionalError, FractionalOperator};

/// Max over accepted steps of the estimated |error of D^α x| (∞-norm over components),
/// and of |D^α x|.
#[derive(Debug, Clone)]
pub struct StepErrorMonitor {
    current: Vec<f64>,
    extrapolated: Vec<f64>,
    /// t0, then the last three accepted times (oldest first), once known.
    t0: f64,
    times: [f64; 3],
    seen: usize,
    max_estimate: f64,
    max_value: f64,
    /// Γ(1−α) of the operator watched, taken once rather than at every step.
    gamma_1ma: f64,
}

impl StepErrorMonitor {
    /// For `op`, reset at t0.
    pub fn new(op: &dyn FractionalOperator, t0: f64) -> Self {
        let dim = op.dim();
        Self {
            current: vec![0.0; dim],
            extrapolated: vec![0.0; dim],
            t0,
            times: [t0; 3],
            seen: 1,
            max_estimate: 0.0,
            max_value: 0.0,
            gamma_1ma: libm::tgamma(1.0 - op.alpha()),
        }
    }

    /// Call with the step's new point just before `op.accept(t, x)`, `op` the operator
    /// the monitor was made for.
    pub fn observe(
        &mut self,
        op: &dyn FractionalOperator,
        t: f64,
        x: &[f64],
    ) -> Result<(), FractionalError> {
        op.evaluate(t, x, &mut self.current)?;
        for &c in &self.current {
            self.max_value = self.max_value.max(c.abs());
        }
        if self.seen >= 3 {
            op.evaluate_extrapolated(t, &mut self.extrapolated)?;
            let w = op.diagonal_weight(t)?;
            let [t2, t1, tn] = self.times;
            let alpha = op.alpha();
            let (ta, tb, h) = (t - t1, t - tn, tn - t1);
            let local = alpha
                * ta.powf(1.0 - alpha)
                * (ta * tb / (1.0 - alpha) - (ta + tb) * ta / (2.0 - alpha)
                    + ta * ta / (3.0 - alpha));
            let history = 0.25 * h.powi(3) * (ta.powf(-alpha) - (t - self.t0).powf(-alpha));
            let gain = (local + history.max(0.0)) / self.gamma_1ma / ((t - t2) * ta * tb);
            if w > 0.0 && gain.is_finite() {
                for (&c, &e) in self.current.iter().zip(&self.extrapolated) {
                    let estimate = ((c - e) / w).abs() * gain;
                    self.max_estimate = self.max_estimate.max(estimate);
                }
            }
        }
        self.times = [self.times[1], self.times[2], t];
        self.seen += 1;
        Ok(())
    }

    /// Largest estimated error of D^α x, in its units.
    pub fn absolute(&self) -> f64 {
        self.max_estimate
    }

    /// Largest |D^α x| seen at the accepted points.
    pub fn max_value(&self) -> f64 {
        self.max_value
    }

    /// `absolute()` relative to `max_value()` (0 while nothing has moved).
    pub fn relative(&self) -> f64 {
        if self.max_value > 0.0 {
            self.max_estimate / self.max_value
        } else {
            0.0
        }
    }
}
