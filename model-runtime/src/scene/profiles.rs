//! Time functions a scene can ask for: input profiles (a value at t) and prescribed
//! motions (position, velocity, acceleration at t).
//!
//! Each one also reports its breakpoints: the times where the value or one of its
//! derivatives is discontinuous. Integrators must stop exactly there; stepping across
//! such a kink silently destroys the order of an adaptive or high-order method.
//!
//! Conventions: piecewise definitions are right-continuous (at a switch time the new
//! piece applies); before its first time a profile holds its starting value.
//! All parameters are validated by the scene parser (finite, ordered), so evaluation
//! never fails.

use serde::Serialize;
use std::f64::consts::PI;

/// An input (force or torque) as a function of time.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Profile {
    /// `value` for all t.
    Constant { value: f64 },
    /// `offset` before `t_step`, `offset + amplitude` from `t_step` on.
    Step {
        amplitude: f64,
        t_step: f64,
        offset: f64,
    },
    /// Linear rise from `offset` to `offset + amplitude` over `[t_start, t_end]`, then held.
    Ramp {
        amplitude: f64,
        t_start: f64,
        t_end: f64,
        offset: f64,
    },
    /// Quintic rest-to-rest transition `offset → offset + amplitude` over `[t_start, t_end]`
    /// (s = (t−t_start)/(t_end−t_start), value = offset + amplitude·(10s³ − 15s⁴ + 6s⁵)):
    /// first and second derivatives vanish at both ends, so the input is C².
    SmoothRamp {
        amplitude: f64,
        t_start: f64,
        t_end: f64,
        offset: f64,
    },
    /// `+amplitude` on `[t_start, t_switch)`, `−amplitude` on `[t_switch, t_end)`, 0 elsewhere.
    BangBang {
        amplitude: f64,
        t_start: f64,
        t_switch: f64,
        t_end: f64,
    },
    /// Piecewise linear through `(t, value)` points sorted strictly in t; held constant
    /// outside the table.
    Table { points: Vec<(f64, f64)> },
    /// `offset + amplitude·sin(2π·frequency·t + phase)`; frequency in Hz, phase in rad.
    Sine {
        amplitude: f64,
        frequency: f64,
        phase: f64,
        offset: f64,
    },
}

impl Profile {
    pub fn value(&self, t: f64) -> f64 {
        match *self {
            Profile::Constant { value } => value,
            Profile::Step {
                amplitude,
                t_step,
                offset,
            } => {
                if t < t_step {
                    offset
                } else {
                    offset + amplitude
                }
            }
            Profile::Ramp {
                amplitude,
                t_start,
                t_end,
                offset,
            } => offset + amplitude * unit_fraction(t, t_start, t_end),
            Profile::SmoothRamp {
                amplitude,
                t_start,
                t_end,
                offset,
            } => {
                // q(s) = 1 − q(1 − s): evaluate on the nearer half so the rest at either
                // end is not lost to cancellation.
                let q = |s: f64| s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
                let s = unit_fraction(t, t_start, t_end);
                offset + amplitude * if s <= 0.5 { q(s) } else { 1.0 - q(1.0 - s) }
            }
            Profile::BangBang {
                amplitude,
                t_start,
                t_switch,
                t_end,
            } => {
                if t < t_start || t >= t_end {
                    0.0
                } else if t < t_switch {
                    amplitude
                } else {
                    -amplitude
                }
            }
            Profile::Table { ref points } => piecewise_linear(points, t),
            Profile::Sine {
                amplitude,
                frequency,
                phase,
                offset,
            } => offset + amplitude * (2.0 * PI * frequency * t + phase).sin(),
        }
    }

    /// Times where the value or a derivative jumps, sorted, without duplicates.
    pub fn breakpoints(&self) -> Vec<f64> {
        let raw = match *self {
            Profile::Constant { .. } | Profile::Sine { .. } => vec![],
            Profile::Step { t_step, .. } => vec![t_step],
            Profile::Ramp { t_start, t_end, .. } | Profile::SmoothRamp { t_start, t_end, .. } => {
                vec![t_start, t_end]
            }
            Profile::BangBang {
                t_start,
                t_switch,
                t_end,
                ..
            } => vec![t_start, t_switch, t_end],
            Profile::Table { ref points } => points.iter().map(|p| p.0).collect(),
        };
        sorted_unique(raw)
    }
}

/// Position, velocity and acceleration of a prescribed coordinate at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionState {
    pub position: f64,
    pub velocity: f64,
    pub acceleration: f64,
}

/// A coordinate driven kinematically instead of by its equation of motion.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Motion {
    /// Held at `position` (the scene's initial value).
    Fixed { position: f64 },
    /// `position0 + omega·t`.
    Rate { position0: f64, omega: f64 },
    /// The spin-up manoeuvre of Kane, Ryan & Banerjee (1987), offset by `position0`:
    /// θ = (Ω/Ts)(t²/2 + (Ts/2π)²(cos(2πt/Ts) − 1)) for t < Ts, Ω(t − Ts/2) after.
    /// Acceleration starts and ends at zero, so θ is C³ at Ts; held before t = 0.
    Spinup { position0: f64, omega: f64, ts: f64 },
    /// A rate ramp with a corner, offset by `position0`: θ̈ = Ω/Ts for 0 ≤ t < Ts, 0
    /// after (θ = Ω t²/(2 Ts), then Ω(t − Ts/2)). The acceleration jumps at t = Ts, so θ
    /// is only C¹ there: the hard case of a prescribed motion whose drive force jumps.
    /// `stop_at_corner = false` hides the corner from the integrators, which then step
    /// across it (for convergence studies: what stepping over a jump costs).
    RateRamp {
        position0: f64,
        omega: f64,
        ts: f64,
        stop_at_corner: bool,
    },
    /// Cubic spline through the points.
    Table(CubicSpline),
}

impl Motion {
    pub fn state(&self, t: f64) -> MotionState {
        match *self {
            Motion::Fixed { position } => MotionState {
                position,
                velocity: 0.0,
                acceleration: 0.0,
            },
            Motion::Rate { position0, omega } => MotionState {
                position: position0 + omega * t,
                velocity: omega,
                acceleration: 0.0,
            },
            Motion::Spinup {
                position0,
                omega,
                ts,
            } => spinup(position0, omega, ts, t),
            Motion::RateRamp {
                position0,
                omega,
                ts,
                ..
            } => rate_ramp(position0, omega, ts, t),
            Motion::Table(ref spline) => spline.state(t),
        }
    }

    pub fn breakpoints(&self) -> Vec<f64> {
        match *self {
            Motion::Fixed { .. } | Motion::Rate { .. } => vec![],
            // t = 0 is where the held branch meets the smooth start: jerk jumps there.
            Motion::Spinup { ts, .. } => vec![0.0, ts],
            Motion::RateRamp {
                ts, stop_at_corner, ..
            } => {
                if stop_at_corner {
                    vec![0.0, ts]
                } else {
                    vec![]
                }
            }
            Motion::Table(ref spline) => spline.knots.clone(),
        }
    }
}

fn spinup(position0: f64, omega: f64, ts: f64, t: f64) -> MotionState {
    if t <= 0.0 {
        return MotionState {
            position: position0,
            velocity: 0.0,
            acceleration: 0.0,
        };
    }
    if t >= ts {
        return MotionState {
            position: position0 + omega * (t - ts / 2.0),
            velocity: omega,
            acceleration: 0.0,
        };
    }
    let k = 2.0 * PI / ts;
    let (s, c) = (k * t).sin_cos();
    let r = omega / ts;
    MotionState {
        // cos(kt) − 1 = −2 sin²(kt/2) avoids cancellation for small t.
        position: position0 + r * (t * t / 2.0 - 2.0 * ((k * t / 2.0).sin() / k).powi(2)),
        velocity: r * (t - s / k),
        acceleration: r * (1.0 - c),
    }
}

fn rate_ramp(position0: f64, omega: f64, ts: f64, t: f64) -> MotionState {
    // Right-continuous at both corners, as the input profiles are: a step starting at a
    // breakpoint evaluates the branch it integrates.
    let (position, velocity, acceleration) = if t < 0.0 {
        (0.0, 0.0, 0.0)
    } else if t < ts {
        let a = omega / ts;
        (a * t * t / 2.0, a * t, a)
    } else {
        (omega * (t - ts / 2.0), omega, 0.0)
    };
    MotionState {
        position: position0 + position,
        velocity,
        acceleration,
    }
}

/// Interpolating cubic spline with, at each end, either a given slope (clamped) or zero
/// curvature (natural). Outside the knots it continues linearly with the end slope, so
/// with natural ends position, velocity and acceleration stay continuous.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CubicSpline {
    pub knots: Vec<f64>,
    pub values: Vec<f64>,
    pub slope_start: Option<f64>,
    pub slope_end: Option<f64>,
    /// Second derivatives at the knots.
    #[serde(skip)]
    curvature: Vec<f64>,
}

/// Why a spline could not be built (the scene parser reports these with locations).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SplineError {
    #[error("a spline needs at least 2 points, got {0}")]
    TooFewPoints(usize),
    #[error("times must increase strictly: point {index} has t = {t} after t = {previous}")]
    NotIncreasing { index: usize, previous: f64, t: f64 },
    #[error("point {0} is not finite")]
    NotFinite(usize),
}

impl CubicSpline {
    pub fn new(
        points: &[(f64, f64)],
        slope_start: Option<f64>,
        slope_end: Option<f64>,
    ) -> Result<Self, SplineError> {
        let n = points.len();
        if n < 2 {
            return Err(SplineError::TooFewPoints(n));
        }
        for (i, p) in points.iter().enumerate() {
            if !p.0.is_finite() || !p.1.is_finite() {
                return Err(SplineError::NotFinite(i));
            }
            if i > 0 && p.0 <= points[i - 1].0 {
                return Err(SplineError::NotIncreasing {
                    index: i,
                    previous: points[i - 1].0,
                    t: p.0,
                });
            }
        }
        if slope_start.is_some_and(|s| !s.is_finite()) || slope_end.is_some_and(|s| !s.is_finite())
        {
            return Err(SplineError::NotFinite(0));
        }
        let t: Vec<f64> = points.iter().map(|p| p.0).collect();
        let y: Vec<f64> = points.iter().map(|p| p.1).collect();
        let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        let slope: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();

        // Tridiagonal system for the knot curvatures M (diagonally dominant: Thomas is stable).
        let mut lower = vec![0.0; n];
        let mut diag = vec![1.0; n];
        let mut upper = vec![0.0; n];
        let mut rhs = vec![0.0; n];
        if let Some(s0) = slope_start {
            diag[0] = 2.0 * h[0];
            upper[0] = h[0];
            rhs[0] = 6.0 * (slope[0] - s0);
        }
        for i in 1..n - 1 {
            lower[i] = h[i - 1];
            diag[i] = 2.0 * (h[i - 1] + h[i]);
            upper[i] = h[i];
            rhs[i] = 6.0 * (slope[i] - slope[i - 1]);
        }
        if let Some(s1) = slope_end {
            lower[n - 1] = h[n - 2];
            diag[n - 1] = 2.0 * h[n - 2];
            rhs[n - 1] = 6.0 * (s1 - slope[n - 2]);
        }
        for i in 1..n {
            let m = lower[i] / diag[i - 1];
            diag[i] -= m * upper[i - 1];
            rhs[i] -= m * rhs[i - 1];
        }
        let mut curvature = vec![0.0; n];
        curvature[n - 1] = rhs[n - 1] / diag[n - 1];
        for i in (0..n - 1).rev() {
            curvature[i] = (rhs[i] - upper[i] * curvature[i + 1]) / diag[i];
        }
        Ok(CubicSpline {
            knots: t,
            values: y,
            slope_start,
            slope_end,
            curvature,
        })
    }

    pub fn state(&self, t: f64) -> MotionState {
        let n = self.knots.len();
        let last = n - 1;
        if t < self.knots[0] || t > self.knots[last] {
            let i = if t < self.knots[0] { 0 } else { last };
            let v = self.segment(i.min(last - 1), self.knots[i]).velocity;
            return MotionState {
                position: self.values[i] + v * (t - self.knots[i]),
                velocity: v,
                acceleration: 0.0,
            };
        }
        // Segment i holds [knots[i], knots[i+1]); the last knot belongs to the last segment.
        let i = self.knots.partition_point(|&k| k <= t).clamp(1, last) - 1;
        self.segment(i, t)
    }

    fn segment(&self, i: usize, t: f64) -> MotionState {
        let (t0, t1) = (self.knots[i], self.knots[i + 1]);
        let (y0, y1) = (self.values[i], self.values[i + 1]);
        let (m0, m1) = (self.curvature[i], self.curvature[i + 1]);
        let h = t1 - t0;
        let (a, b) = (t1 - t, t - t0);
        let c0 = y0 / h - m0 * h / 6.0;
        let c1 = y1 / h - m1 * h / 6.0;
        MotionState {
            position: (m0 * a * a * a + m1 * b * b * b) / (6.0 * h) + c0 * a + c1 * b,
            velocity: (m1 * b * b - m0 * a * a) / (2.0 * h) - c0 + c1,
            acceleration: (m0 * a + m1 * b) / h,
        }
    }
}

/// 0 before `t0`, 1 after `t1`, linear between (t1 > t0 is validated by the parser).
fn unit_fraction(t: f64, t0: f64, t1: f64) -> f64 {
    if t <= t0 {
        0.0
    } else if t >= t1 {
        1.0
    } else {
        (t - t0) / (t1 - t0)
    }
}

fn piecewise_linear(points: &[(f64, f64)], t: f64) -> f64 {
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return 0.0;
    };
    if t <= first.0 {
        return first.1;
    }
    if t >= last.0 {
        return last.1;
    }
    let i = points.partition_point(|p| p.0 <= t);
    let (a, b) = (points[i - 1], points[i]);
    a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
}

fn sorted_unique(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of position and velocity agree with the analytic velocity and
    /// acceleration (h chosen so truncation and round-off are both ~1e-8 relative).
    fn check_derivatives(m: &Motion, times: &[f64], scale: f64) {
        let h = 1e-5;
        for &t in times {
            let s = m.state(t);
            let (p, q) = (m.state(t + h), m.state(t - h));
            let fd_v = (p.position - q.position) / (2.0 * h);
            let fd_a = (p.velocity - q.velocity) / (2.0 * h);
            assert!(
                (fd_v - s.velocity).abs() <= 1e-6 * scale,
                "{m:?} t={t}: v {} vs fd {fd_v}",
                s.velocity
            );
            assert!(
                (fd_a - s.acceleration).abs() <= 1e-6 * scale,
                "{m:?} t={t}: a {} vs fd {fd_a}",
                s.acceleration
            );
        }
    }

    #[test]
    fn spinup_derivatives_match_finite_differences() {
        let m = Motion::Spinup {
            position0: 0.3,
            omega: 4.0,
            ts: 15.0,
        };
        let times: Vec<f64> = (1..60).map(|i| i as f64 * 0.51).collect();
        check_derivatives(&m, &times, 4.0);
    }

    /// Away from the corner the derivatives agree with finite differences; at Ts the
    /// position and rate are continuous (θ = ΩTs/2, θ̇ = Ω from both sides) and the
    /// acceleration jumps from Ω/Ts to 0; the corner is a breakpoint unless hidden.
    #[test]
    fn rate_ramp_is_c1_with_its_acceleration_jump_at_ts() {
        let (omega, ts) = (4.0, 0.99);
        let m = Motion::RateRamp {
            position0: 0.2,
            omega,
            ts,
            stop_at_corner: true,
        };
        let times: Vec<f64> = [0.1, 0.37, 0.8, 1.2, 1.9].to_vec();
        check_derivatives(&m, &times, 4.0);
        let (before, after) = (m.state(ts - 1e-12), m.state(ts));
        assert!((before.position - (0.2 + omega * ts / 2.0)).abs() < 1e-11);
        assert!((after.position - (0.2 + omega * ts / 2.0)).abs() < 1e-15);
        assert!((before.velocity - omega).abs() < 1e-11 && after.velocity == omega);
        assert_eq!(before.acceleration, omega / ts);
        assert_eq!(after.acceleration, 0.0);
        assert_eq!(m.breakpoints(), vec![0.0, ts]);
        let hidden = Motion::RateRamp {
            position0: 0.2,
            omega,
            ts,
            stop_at_corner: false,
        };
        assert!(hidden.breakpoints().is_empty());
        assert_eq!(hidden.state(0.5), m.state(0.5));
    }

    #[test]
    fn spinup_is_continuous_at_ts_with_the_published_end_values() {
        let (omega, ts) = (4.0, 15.0);
        let m = Motion::Spinup {
            position0: 0.0,
            omega,
            ts,
        };
        let eps = 1e-9;
        let (l, r) = (m.state(ts - eps), m.state(ts + eps));
        // θ(Ts) = ΩTs/2, θ'(Ts) = Ω, θ''(Ts) = 0 from the closed form.
        for s in [l, r] {
            assert!((s.position - omega * ts / 2.0).abs() < 1e-8);
            assert!((s.velocity - omega).abs() < 1e-8);
            assert!(s.acceleration.abs() < 1e-8);
        }
        // Starts at rest with zero acceleration.
        let s = m.state(1e-9);
        assert!(
            s.position.abs() < 1e-15 && s.velocity.abs() < 1e-12 && s.acceleration.abs() < 1e-12
        );
        // Mean acceleration over [0, Ts] is Ω/Ts (acceleration = (Ω/Ts)(1 − cos)).
        assert!((m.state(ts / 2.0).acceleration - 2.0 * omega / ts).abs() < 1e-12);
        assert_eq!(m.breakpoints(), vec![0.0, ts]);
    }

    #[test]
    fn rate_and_fixed_are_exact() {
        let m = Motion::Rate {
            position0: 1.0,
            omega: -2.0,
        };
        assert_eq!(m.state(3.0).position, -5.0);
        check_derivatives(&m, &[0.5, 2.0], 2.0);
        let f = Motion::Fixed { position: 0.7 };
        assert_eq!(
            f.state(9.0),
            MotionState {
                position: 0.7,
                velocity: 0.0,
                acceleration: 0.0
            }
        );
    }

    #[test]
    fn clamped_spline_reproduces_a_cubic_exactly() {
        // A clamped cubic spline is exact for any cubic polynomial.
        let f = |t: f64| {
            (
                1.0 - 2.0 * t + 0.5 * t * t - 0.3 * t * t * t,
                -2.0 + t - 0.9 * t * t,
                1.0 - 1.8 * t,
            )
        };
        let ts = [0.0, 0.3, 1.1, 1.5, 2.6, 3.0];
        let pts: Vec<(f64, f64)> = ts.iter().map(|&t| (t, f(t).0)).collect();
        let sp = CubicSpline::new(&pts, Some(f(0.0).1), Some(f(3.0).1)).unwrap();
        for i in 0..=300 {
            let t = i as f64 * 0.01;
            let s = sp.state(t);
            let (p, v, a) = f(t);
            assert!((s.position - p).abs() < 1e-12, "t={t}");
            assert!((s.velocity - v).abs() < 1e-11, "t={t}");
            assert!((s.acceleration - a).abs() < 1e-10, "t={t}");
        }
        let m = Motion::Table(sp);
        check_derivatives(&m, &[0.15, 0.7, 1.3, 2.0, 2.8], 10.0);
        assert_eq!(m.breakpoints(), ts.to_vec());
    }

    #[test]
    fn natural_spline_interpolates_and_extends_smoothly() {
        let pts = [(0.0, 0.0), (1.0, 1.0), (2.0, 0.0), (4.0, 2.0)];
        let sp = CubicSpline::new(&pts, None, None).unwrap();
        for &(t, y) in &pts {
            assert!((sp.state(t).position - y).abs() < 1e-14);
        }
        // Natural ends: zero curvature, so linear extrapolation is C² at the ends.
        for t in [0.0, 4.0] {
            let (inside, outside) = (
                sp.state(t),
                sp.state(if t == 0.0 { -1e-9 } else { 4.0 + 1e-9 }),
            );
            assert!(inside.acceleration.abs() < 1e-12);
            assert!((inside.velocity - outside.velocity).abs() < 1e-8);
        }
        // Interior continuity of velocity and acceleration at knots.
        for t in [1.0, 2.0] {
            let (l, r) = (sp.state(t - 1e-9), sp.state(t + 1e-9));
            assert!((l.velocity - r.velocity).abs() < 1e-7);
            assert!((l.acceleration - r.acceleration).abs() < 1e-7);
        }
        check_derivatives(&Motion::Table(sp.clone()), &[0.5, 1.5, 3.0, 5.0, -0.5], 5.0);
        // Natural spline through collinear points is that line.
        let line = CubicSpline::new(&[(0.0, 1.0), (1.0, 3.0), (3.0, 7.0)], None, None).unwrap();
        assert!((line.state(2.2).position - 5.4).abs() < 1e-14);
    }

    #[test]
    fn spline_rejects_bad_tables() {
        assert_eq!(
            CubicSpline::new(&[(0.0, 1.0)], None, None),
            Err(SplineError::TooFewPoints(1))
        );
        assert!(matches!(
            CubicSpline::new(&[(0.0, 1.0), (1.0, 1.0), (1.0, 2.0)], None, None),
            Err(SplineError::NotIncreasing { index: 2, .. })
        ));
        assert_eq!(
            CubicSpline::new(&[(0.0, 1.0), (1.0, f64::NAN)], None, None),
            Err(SplineError::NotFinite(1))
        );
    }

    #[test]
    fn bang_bang_is_a_zero_net_impulse() {
        let p = Profile::BangBang {
            amplitude: 2.0,
            t_start: 0.0,
            t_switch: 0.5,
            t_end: 1.0,
        };
        assert_eq!(
            (
                p.value(0.0),
                p.value(0.49),
                p.value(0.5),
                p.value(0.99),
                p.value(1.0)
            ),
            (2.0, 2.0, -2.0, -2.0, 0.0)
        );
        // Midpoint rule with no sample on a breakpoint is exact for a piecewise constant.
        let n = 1000;
        let impulse: f64 = (0..n)
            .map(|i| p.value((i as f64 + 0.5) / n as f64) / n as f64)
            .sum();
        assert!(impulse.abs() < 1e-12);
        assert_eq!(p.breakpoints(), vec![0.0, 0.5, 1.0]);
    }

    #[test]
    fn ramps_steps_tables_and_sines() {
        let step = Profile::Step {
            amplitude: 3.0,
            t_step: 1.0,
            offset: -1.0,
        };
        assert_eq!((step.value(0.999), step.value(1.0)), (-1.0, 2.0));
        let ramp = Profile::Ramp {
            amplitude: 4.0,
            t_start: 1.0,
            t_end: 3.0,
            offset: 1.0,
        };
        assert_eq!(
            (ramp.value(0.0), ramp.value(2.0), ramp.value(9.0)),
            (1.0, 3.0, 5.0)
        );
        let smooth = Profile::SmoothRamp {
            amplitude: 4.0,
            t_start: 1.0,
            t_end: 3.0,
            offset: 1.0,
        };
        // Symmetric about the midpoint, rest at both ends (first derivative ~0 by FD).
        assert!((smooth.value(2.0) - 3.0).abs() < 1e-14);
        assert!((smooth.value(1.5) + smooth.value(2.5) - 6.0).abs() < 1e-14);
        let h = 1e-5;
        for t in [1.0, 3.0] {
            assert!(((smooth.value(t + h) - smooth.value(t - h)) / (2.0 * h)).abs() < 1e-9);
        }
        let table = Profile::Table {
            points: vec![(0.0, 0.0), (1.0, 2.0), (3.0, -2.0)],
        };
        assert_eq!(
            (
                table.value(-1.0),
                table.value(0.5),
                table.value(2.0),
                table.value(7.0)
            ),
            (0.0, 1.0, 0.0, -2.0)
        );
        let sine = Profile::Sine {
            amplitude: 2.0,
            frequency: 0.5,
            phase: 0.0,
            offset: 1.0,
        };
        assert!((sine.value(0.5) - 3.0).abs() < 1e-14);
        assert!(sine.breakpoints().is_empty());
    }
}
