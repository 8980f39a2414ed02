//! Dormand–Prince 5(4) (Hairer, Nørsett & Wanner I, II.5; their code DOPRI5).
//!
//! Seven stages, FSAL (the last stage is the next step's first), local extrapolation
//! (the 5th-order solution is propagated), the 4th-order continuous extension of Hairer's
//! `CONTD5` for samples, Hairer's PI step control (β = 0.04, safety 0.9, step ratio in
//! [0.2, 10]) and his initial-step algorithm.

use super::control::{
    check, eval, first_non_finite, stage_time, NonFinite, PiController, Probe, Scratch,
    StepSettings, StepSpan, Verdict,
};
use super::{IntegrateError, OdeSystem, Options, Quantity, Stepper, Work};

pub(crate) const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];

pub(crate) const A: [[f64; 6]; 7] = [
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];

/// Weights of the propagated 5th-order solution (= last row of `A`, FSAL); the stepper
/// reads them through `A[6]`.
#[cfg(test)]
pub(crate) const B: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];

/// `b - b̂`: the error estimate is `h Σ E_i k_i`.
pub(crate) const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Dense-output coefficients of Hairer's `CONTD5`.
pub(crate) const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

pub(crate) struct Dopri5 {
    set: StepSettings,
    h: f64,
    ctrl: PiController,
    t_prev: f64,
    t: f64,
    y: Vec<f64>,
    y_new: Vec<f64>,
    k: [Vec<f64>; 7],
    tmp: Vec<f64>,
    err: Vec<f64>,
    /// Continuous extension of the last accepted step.
    rcont: [Vec<f64>; 5],
}

impl Dopri5 {
    pub(crate) fn new(n: usize, opts: &Options, span: f64) -> Self {
        let z = || vec![0.0; n];
        Self {
            set: StepSettings::new(n, opts, span),
            h: opts.step.unwrap_or(0.0),
            ctrl: PiController::hairer(5.0, 0.2, 10.0),
            t_prev: 0.0,
            t: 0.0,
            y: z(),
            y_new: z(),
            k: std::array::from_fn(|_| z()),
            tmp: z(),
            err: z(),
            rcont: std::array::from_fn(|_| z()),
        }
    }

    /// Stage `s` (1..7): `k[s] = F(t + c_s h, y + h Σ a_sj k_j)`.
    fn stage<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        s: usize,
        step: StepSpan,
        work: &mut Work,
    ) -> Result<Option<NonFinite>, IntegrateError> {
        let StepSpan {
            t,
            h,
            t_new,
            at_break,
        } = step;
        let n = self.y.len();
        let (done, rest) = self.k.split_at_mut(s);
        let target: &mut Vec<f64> = if s == 6 {
            &mut self.y_new
        } else {
            &mut self.tmp
        };
        for i in 0..n {
            let mut acc = 0.0;
            for (j, kj) in done.iter().enumerate() {
                acc += A[s][j] * kj[i];
            }
            target[i] = self.y[i] + h * acc;
        }
        let ts = stage_time(t, h, C[s], t_new, at_break);
        let arg: &[f64] = if s == 6 { &self.y_new } else { &self.tmp };
        // A trial stage that overflowed is a step too long, not a model failure: the
        // caller rejects it and shrinks the step (the model would only fail on it).
        if let Some(component) = first_non_finite(arg) {
            return Ok(Some(NonFinite {
                t: ts,
                component,
                quantity: Quantity::State,
            }));
        }
        eval(sys, ts, arg, &mut rest[0], &mut work.stats)
    }
}

impl<S: OdeSystem + ?Sized> Stepper<S> for Dopri5 {
    fn start(
        &mut self,
        sys: &mut S,
        t0: f64,
        t_eval: f64,
        y0: &[f64],
        work: &mut Work,
    ) -> Result<(), IntegrateError> {
        self.t = t0;
        self.t_prev = t0;
        self.y.copy_from_slice(y0);
        check(eval(sys, t_eval, &self.y, &mut self.k[0], &mut work.stats)?)?;
        self.h = self.set.first_step(
            sys,
            Probe {
                t: t_eval,
                y: &self.y,
                f: &self.k[0],
            },
            5.0,
            Scratch {
                y: &mut self.tmp,
                f: &mut self.y_new,
            },
            &mut work.stats,
        )?;
        Ok(())
    }

    fn restart(&mut self, sys: &mut S, t_eval: f64, work: &mut Work) -> Result<(), IntegrateError> {
        check(eval(sys, t_eval, &self.y, &mut self.k[0], &mut work.stats)?)?;
        self.ctrl.reset();
        Ok(())
    }

    fn proposed_step(&self) -> f64 {
        self.h
    }

    fn attempt(
        &mut self,
        sys: &mut S,
        t: f64,
        t_new: f64,
        at_break: bool,
        work: &mut Work,
    ) -> Result<bool, IntegrateError> {
        let h = t_new - t;
        let n = self.y.len();
        for s in 1..7 {
            let step = StepSpan {
                t,
                h,
                t_new,
                at_break,
            };
            if let Some(nf) = self.stage(sys, s, step, work)? {
                if self.set.fixed.is_some() {
                    return Err(nf.into_error());
                }
                work.nonfinite = Some(nf);
                if let Verdict::Reject { h_next } =
                    self.ctrl.judge(f64::INFINITY, h, self.set.h_max)
                {
                    self.h = h_next;
                }
                return Ok(false);
            }
        }
        if let Some(component) = first_non_finite(&self.y_new) {
            let nf = NonFinite {
                t: t_new,
                component,
                quantity: Quantity::State,
            };
            if self.set.fixed.is_some() {
                return Err(nf.into_error());
            }
            work.nonfinite = Some(nf);
            if let Verdict::Reject { h_next } = self.ctrl.judge(f64::INFINITY, h, self.set.h_max) {
                self.h = h_next;
            }
            return Ok(false);
        }
        if self.set.fixed.is_none() {
            for i in 0..n {
                let mut e = 0.0;
                for (s, ks) in self.k.iter().enumerate() {
                    e += E[s] * ks[i];
                }
                self.err[i] = h * e;
            }
            let err = self.set.error_norm(&self.err, &self.y, &self.y_new);
            match self.ctrl.judge(err, h, self.set.h_max) {
                Verdict::Accept { h_next } => self.h = h_next,
                Verdict::Reject { h_next } => {
                    self.h = h_next;
                    return Ok(false);
                }
            }
        }
        // Continuous extension (Hairer's CONTD5) of the accepted step.
        for i in 0..n {
            let ydiff = self.y_new[i] - self.y[i];
            let bspl = h * self.k[0][i] - ydiff;
            self.rcont[0][i] = self.y[i];
            self.rcont[1][i] = ydiff;
            self.rcont[2][i] = bspl;
            self.rcont[3][i] = ydiff - h * self.k[6][i] - bspl;
            let mut d = 0.0;
            for (s, ks) in self.k.iter().enumerate() {
                d += D[s] * ks[i];
            }
            self.rcont[4][i] = h * d;
        }
        std::mem::swap(&mut self.y, &mut self.y_new);
        self.k.swap(0, 6);
        self.t_prev = t;
        self.t = t_new;
        Ok(true)
    }

    fn state(&self) -> &[f64] {
        &self.y
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) {
        let theta = (t - self.t_prev) / (self.t - self.t_prev);
        let theta1 = 1.0 - theta;
        let r = &self.rcont;
        for i in 0..out.len() {
            out[i] = r[0][i]
                + theta * (r[1][i] + theta1 * (r[2][i] + theta * (r[3][i] + theta1 * r[4][i])));
        }
    }

    fn notify_accepted(&mut self, sys: &mut S, t: f64) {
        sys.step_accepted(t, &self.y);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::tests::order_defect;

    fn a_full() -> Vec<Vec<f64>> {
        (0..7)
            .map(|i| (0..7).map(|j| if j < 6 { A[i][j] } else { 0.0 }).collect())
            .collect()
    }

    #[test]
    fn tableau_satisfies_the_order_conditions() {
        let a = a_full();
        for (i, row) in a.iter().enumerate() {
            assert!((row.iter().sum::<f64>() - C[i]).abs() < 1e-15);
        }
        assert!(order_defect(&a, &B, 1.0, 5) < 1e-14, "5th-order solution");
        let bhat: Vec<f64> = B.iter().zip(&E).map(|(b, e)| b - e).collect();
        assert!(
            order_defect(&a, &bhat, 1.0, 4) < 1e-14,
            "4th-order embedding"
        );
        assert!(
            order_defect(&a, &bhat, 1.0, 5) > 1e-4,
            "the embedding is not 5th order"
        );
        // FSAL: the last stage is evaluated at the propagated solution.
        for j in 0..6 {
            assert_eq!(A[6][j], B[j]);
        }
    }

    /// Weights `b(θ)` of the continuous extension, read off Hairer's CONTD5 formula.
    fn dense_weights(theta: f64) -> Vec<f64> {
        let t1 = 1.0 - theta;
        (0..7)
            .map(|i| {
                let d1 = if i == 0 { 1.0 } else { 0.0 };
                let d7 = if i == 6 { 1.0 } else { 0.0 };
                let b = B[i];
                // y0 + θ(ydiff + θ1(bspl + θ(ydiff - h k7 - bspl + θ1 h Σ d k)))
                theta * b + theta * t1 * ((d1 - b) + theta * (b - d7 - (d1 - b) + t1 * D[i]))
            })
            .collect()
    }

    #[test]
    fn continuous_extension_is_fourth_order_and_matches_the_step() {
        let a = a_full();
        for theta in [0.1, 0.37, 0.5, 0.8, 1.0] {
            let b = dense_weights(theta);
            assert!(order_defect(&a, &b, theta, 4) < 1e-13, "θ = {theta}");
        }
        let b1 = dense_weights(1.0);
        for i in 0..7 {
            assert!((b1[i] - B[i]).abs() < 1e-15);
        }
    }
}
