//! Classical fourth-order Runge–Kutta with a fixed step.
//!
//! Samples between steps come from cubic Hermite interpolation on `(y, F)` at both ends
//! (interpolation error `O(h⁴)`, the method's own order). `F` at the step's end is the
//! next step's first stage, so the interpolant costs nothing except after a breakpoint,
//! where the right-limit derivative is evaluated anew.

use super::control::{check, eval, first_non_finite, hermite, stage_time};
use super::{IntegrateError, OdeSystem, Options, Quantity, Stepper, Work};

pub(crate) struct Rk4 {
    h: f64,
    t_prev: f64,
    t: f64,
    y: Vec<f64>,
    /// `F(t, y)`: the next step's first stage (right limit after a breakpoint).
    f: Vec<f64>,
    y_prev: Vec<f64>,
    f_prev: Vec<f64>,
    /// `F` at the end of the last step, left limit: the interpolant's end slope.
    f_end: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4 {
    pub(crate) fn new(n: usize, opts: &Options) -> Self {
        let z = || vec![0.0; n];
        Self {
            // Presence is checked by `validate`.
            h: opts.step.unwrap_or(f64::NAN),
            t_prev: 0.0,
            t: 0.0,
            y: z(),
            f: z(),
            y_prev: z(),
            f_prev: z(),
            f_end: z(),
            k2: z(),
            k3: z(),
            k4: z(),
            tmp: z(),
        }
    }
}

impl<S: OdeSystem + ?Sized> Stepper<S> for Rk4 {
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
        check(eval(sys, t_eval, &self.y, &mut self.f, &mut work.stats)?)
    }

    fn restart(&mut self, sys: &mut S, t_eval: f64, work: &mut Work) -> Result<(), IntegrateError> {
        check(eval(sys, t_eval, &self.y, &mut self.f, &mut work.stats)?)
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
        let stats = &mut work.stats;
        // Elementwise over zipped slices (no index checks); the same expressions as
        // written per index, so the same operations in the same order.
        for ((x, y), f) in self.tmp.iter_mut().zip(&self.y).zip(&self.f) {
            *x = y + 0.5 * h * f;
        }
        check(eval(sys, t + 0.5 * h, &self.tmp, &mut self.k2, stats)?)?;
        for ((x, y), k2) in self.tmp.iter_mut().zip(&self.y).zip(&self.k2) {
            *x = y + 0.5 * h * k2;
        }
        check(eval(sys, t + 0.5 * h, &self.tmp, &mut self.k3, stats)?)?;
        for ((x, y), k3) in self.tmp.iter_mut().zip(&self.y).zip(&self.k3) {
            *x = y + h * k3;
        }
        let t_end_stage = stage_time(t, h, 1.0, t_new, at_break);
        check(eval(sys, t_end_stage, &self.tmp, &mut self.k4, stats)?)?;
        for ((((x, y), f), (k2, k3)), k4) in self
            .tmp
            .iter_mut()
            .zip(&self.y)
            .zip(&self.f)
            .zip(self.k2.iter().zip(&self.k3))
            .zip(&self.k4)
        {
            *x = y + h / 6.0 * (f + 2.0 * (k2 + k3) + k4);
        }
        if let Some(component) = first_non_finite(&self.tmp) {
            return Err(IntegrateError::NonFinite {
                t: t_new,
                component,
                quantity: Quantity::State,
            });
        }
        check(eval(sys, t_end_stage, &self.tmp, &mut self.f_end, stats)?)?;
        std::mem::swap(&mut self.y_prev, &mut self.y);
        std::mem::swap(&mut self.y, &mut self.tmp);
        std::mem::swap(&mut self.f_prev, &mut self.f);
        self.f.copy_from_slice(&self.f_end);
        self.t_prev = t;
        self.t = t_new;
        Ok(true)
    }

    fn state(&self) -> &[f64] {
        &self.y
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) {
        let h = self.t - self.t_prev;
        let theta = (t - self.t_prev) / h;
        hermite(
            theta,
            h,
            &self.y_prev,
            &self.f_prev,
            &self.y,
            &self.f_end,
            out,
        );
    }

    fn notify_accepted(&mut self, sys: &mut S, t: f64) {
        sys.step_accepted(t, &self.y);
    }
}
