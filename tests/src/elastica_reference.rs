//! Independent, geometrically exact reference for the spin-up: the inextensible planar
//! elastica in its slope angle ψ(s, t) (s the arc length, measured in the hub frame that
//! turns by the prescribed θ(t)), clamped at the hub, free at the tip, no payload.
//!
//! Every point is r(s) = ∫₀ˢ e(θ + ψ) dσ with e(α) = (cos α, sin α): inextensibility is
//! exact and the foreshortening, the stiffening and the Coriolis coupling all follow from
//! it, with no ordering and no pruning. The virtual work
//! ∫ρ r̈·δr ds + ∫EI ψ'δψ' ds = 0, with r̈ = ∫₀ˢ [n(θ̈ + ψ̈) − e(θ̇ + ψ̇)²] dσ and
//! n = e' = (−sin, cos), discretized by Ritz, ψ = Σ q_k φ_k with φ_k' = P_k (Legendre, so
//! ∫EIφ_k'φ_l' is diagonal; ψ(0) = 0 is the clamp, ψ'(L) = 0 the free end's natural
//! condition), gives
//!
//!   M(q) q̈ = −ρ∫ a_k·∫₀ˢ[n θ̈ − e(θ̇ + ψ̇)²] dσ ds − EI∫ψ'φ_k' ds,
//!   a_k(s) = ∂r/∂q_k = ∫₀ˢ n φ_k dσ,   M_kl = ρ∫ a_k·a_l ds.
//!
//! Dot products do not depend on the frame, so everything is evaluated with θ = 0 (angles
//! relative to the hub frame); the tip's deflection along the hub frame's r2 is
//! v_tip = ∫₀ᴸ sin ψ ds. The integrals ∫₀ˢ are taken on Gauss–Legendre nodes by the exact
//! integral of the nodes' interpolating polynomial (a spectral cumulative-integration
//! matrix); time by the classical fourth-order Runge–Kutta method at a fixed step.
//! Linearized about ψ = 0 the equations are the stiffened beam of
//! [`crate::spinup_reference`]: the two references are checked against each other at small
//! amplitude in `tests/tests/foreshortening_spinup.rs`.

use crate::rotating_reference::Lu;
use crate::spinup_reference::{gauss, legendre, SpinupBeam};

struct Grid {
    /// Nodes s_i and weights w_i on [0, L].
    s: Vec<f64>,
    w: Vec<f64>,
    /// q[i][j]: ∫₀^{s_i} ℓ_j, ℓ_j the Lagrange polynomial of node j.
    cumulative: Vec<Vec<f64>>,
    /// phi[k][i] = φ_k(s_i), dphi[k][i] = φ_k'(s_i).
    phi: Vec<Vec<f64>>,
    dphi: Vec<Vec<f64>>,
}

fn grid(length: f64, modes: usize, nodes: usize) -> Grid {
    let g = gauss(nodes);
    let xi: Vec<f64> = g.iter().map(|p| p.0).collect();
    // Barycentric weights of the nodes.
    let bw: Vec<f64> = (0..nodes)
        .map(|j| {
            1.0 / (0..nodes)
                .filter(|&k| k != j)
                .map(|k| xi[j] - xi[k])
                .product::<f64>()
        })
        .collect();
    let lagrange = |t: f64| -> Vec<f64> {
        if let Some(j) = xi.iter().position(|&x| x == t) {
            let mut e = vec![0.0; nodes];
            e[j] = 1.0;
            return e;
        }
        let v: Vec<f64> = (0..nodes).map(|j| bw[j] / (t - xi[j])).collect();
        let sum: f64 = v.iter().sum();
        v.iter().map(|x| x / sum).collect()
    };
    let half = 0.5 * length;
    // ℓ_j has degree nodes − 1: the same Gauss rule mapped to [−1, ξ_i] integrates it exactly.
    let cumulative = xi
        .iter()
        .map(|&x| {
            let mut row = vec![0.0; nodes];
            for &(t, w) in &g {
                let tt = -1.0 + (x + 1.0) * (t + 1.0) / 2.0;
                let ww = w * (x + 1.0) / 2.0 * half;
                for (r, l) in row.iter_mut().zip(lagrange(tt)) {
                    *r += ww * l;
                }
            }
            row
        })
        .collect();
    let mut phi = vec![vec![0.0; nodes]; modes];
    let mut dphi = vec![vec![0.0; nodes]; modes];
    for (i, &x) in xi.iter().enumerate() {
        let p = legendre(modes + 1, x);
        for k in 0..modes {
            // φ_k(s) = (L/2)∫₋₁^ξ P_k, φ_k' = P_k.
            phi[k][i] = half
                * if k == 0 {
                    x + 1.0
                } else {
                    (p[k + 1] - p[k - 1]) / (2.0 * k as f64 + 1.0)
                };
            dphi[k][i] = p[k];
        }
    }
    Grid {
        s: xi.iter().map(|x| half * (1.0 + x)).collect(),
        w: g.iter().map(|p| p.1 * half).collect(),
        cumulative,
        phi,
        dphi,
    }
}

struct Elastica<'a> {
    beam: &'a SpinupBeam,
    g: Grid,
    /// Diagonal bending stiffness EI∫φ_k'².
    stiffness: Vec<f64>,
}

impl Elastica<'_> {
    fn psi(&self, c: &[f64]) -> Vec<f64> {
        (0..self.g.s.len())
            .map(|i| c.iter().zip(&self.g.phi).map(|(q, p)| q * p[i]).sum())
            .collect()
    }

    fn cumulate(&self, f: &[f64]) -> Vec<f64> {
        self.g
            .cumulative
            .iter()
            .map(|r| r.iter().zip(f).map(|(a, b)| a * b).sum())
            .collect()
    }

    /// (q̇, q̈) at time t.
    fn rhs(&self, t: f64, q: &[f64], qd: &[f64]) -> Result<(Vec<f64>, Vec<f64>), String> {
        let (wt, at) = self.beam.hub(t);
        let (k, ng) = (q.len(), self.g.s.len());
        let (psi, psid) = (self.psi(q), self.psi(qd));
        let (sn, cs): (Vec<f64>, Vec<f64>) = psi.iter().map(|p| p.sin_cos()).unzip();
        // a_k = ∫₀ˢ n φ_k, n = (−sin ψ, cos ψ).
        let a: Vec<[Vec<f64>; 2]> = (0..k)
            .map(|m| {
                let fx: Vec<f64> = (0..ng).map(|i| -sn[i] * self.g.phi[m][i]).collect();
                let fy: Vec<f64> = (0..ng).map(|i| cs[i] * self.g.phi[m][i]).collect();
                [self.cumulate(&fx), self.cumulate(&fy)]
            })
            .collect();
        let rho = self.beam.rho;
        let mut mass = vec![vec![0.0; k]; k];
        for r in 0..k {
            for c in 0..=r {
                let v: f64 = (0..ng)
                    .map(|i| self.g.w[i] * (a[r][0][i] * a[c][0][i] + a[r][1][i] * a[c][1][i]))
                    .sum();
                mass[r][c] = rho * v;
                mass[c][r] = rho * v;
            }
        }
        // ∫₀ˢ [n θ̈ − e (θ̇ + ψ̇)²].
        let wsq: Vec<f64> = psid.iter().map(|p| (wt + p).powi(2)).collect();
        let ax: Vec<f64> = (0..ng).map(|i| -sn[i] * at - cs[i] * wsq[i]).collect();
        let ay: Vec<f64> = (0..ng).map(|i| cs[i] * at - sn[i] * wsq[i]).collect();
        let (rx, ry) = (self.cumulate(&ax), self.cumulate(&ay));
        let f: Vec<f64> = (0..k)
            .map(|m| {
                let inertia: f64 = (0..ng)
                    .map(|i| self.g.w[i] * (a[m][0][i] * rx[i] + a[m][1][i] * ry[i]))
                    .sum();
                -rho * inertia - self.stiffness[m] * q[m]
            })
            .collect();
        let lu = Lu::new(mass).ok_or("singular elastica mass matrix")?;
        Ok((qd.to_vec(), lu.solve(&f)))
    }

    fn tip(&self, q: &[f64]) -> f64 {
        let psi = self.psi(q);
        psi.iter().zip(&self.g.w).map(|(p, w)| w * p.sin()).sum()
    }
}

/// The elastica's v_tip(t) at t = k·`every` up to `duration`, with `modes` slope functions,
/// `nodes` quadrature nodes and `steps_per_sample` RK4 steps per sample.
pub fn tip_history(
    beam: &SpinupBeam,
    modes: usize,
    nodes: usize,
    duration: f64,
    every: f64,
    steps_per_sample: usize,
) -> Result<Vec<(f64, f64)>, String> {
    history(
        beam,
        modes,
        nodes,
        duration,
        every,
        steps_per_sample,
        |el, q| el.tip(q),
    )
}

/// What the deflection models' curvature v'' leaves out of the exact one, at one instant.
///
/// With the slope ψ and inextensibility, v' = sin ψ, so v'' = ψ' cos ψ while the curvature
/// is ψ' = v''/√(1 − v'²) = v''(1 + v'²/2 + ...): the terms cubic in the deflection that a
/// bending moment EI v'' lacks.
#[derive(Clone, Copy, Debug, Default)]
pub struct CurvatureGap {
    /// Largest |ψ| over the span (rad).
    pub max_slope: f64,
    /// Largest |ψ'| over the span (1/m).
    pub max_curvature: f64,
    /// Largest |ψ' − v''| = |ψ'(1 − cos ψ)| over the span (1/m).
    pub max_cubic: f64,
    /// Bending energy ½∫EIψ'² (J) and its share the model's ½∫EI v''² misses.
    pub energy: f64,
    pub energy_missing: f64,
    /// The tip's foreshortening u_f(L) = ∫(cos ψ − 1) ds (m), whose axial inertia the
    /// foreshortening arm neglects.
    pub tip_foreshortening: f64,
}

/// [`CurvatureGap`] at each sample of the same run as [`tip_history`].
pub fn curvature_history(
    beam: &SpinupBeam,
    modes: usize,
    nodes: usize,
    duration: f64,
    every: f64,
    steps_per_sample: usize,
) -> Result<Vec<(f64, CurvatureGap)>, String> {
    history(
        beam,
        modes,
        nodes,
        duration,
        every,
        steps_per_sample,
        |el, q| {
            let psi = el.psi(q);
            let mut gap = CurvatureGap::default();
            for (i, p) in psi.iter().enumerate() {
                let k: f64 = q.iter().zip(&el.g.dphi).map(|(c, d)| c * d[i]).sum();
                let v2 = k * p.cos();
                gap.max_slope = gap.max_slope.max(p.abs());
                gap.max_curvature = gap.max_curvature.max(k.abs());
                gap.max_cubic = gap.max_cubic.max((k - v2).abs());
                gap.energy += 0.5 * el.beam.ei * el.g.w[i] * k * k;
                gap.energy_missing += 0.5 * el.beam.ei * el.g.w[i] * (k * k - v2 * v2);
                gap.tip_foreshortening += el.g.w[i] * (p.cos() - 1.0);
            }
            gap
        },
    )
}

/// Integrate the elastica from rest and observe it at every sample.
fn history<T: Default>(
    beam: &SpinupBeam,
    modes: usize,
    nodes: usize,
    duration: f64,
    every: f64,
    steps_per_sample: usize,
    observe: impl Fn(&Elastica, &[f64]) -> T,
) -> Result<Vec<(f64, T)>, String> {
    if modes < 2 || nodes < modes + 4 {
        return Err(format!(
            "need at least 2 slope functions and modes + 4 nodes (got {modes}, {nodes})"
        ));
    }
    if !(every > 0.0 && duration > 0.0 && steps_per_sample > 0) {
        return Err(format!(
            "need every > 0, duration > 0 and steps_per_sample > 0 (got {every}, {duration}, {steps_per_sample})"
        ));
    }
    let g = grid(beam.length, modes, nodes);
    let stiffness = (0..modes)
        .map(|k| {
            beam.ei
                * g.dphi[k]
                    .iter()
                    .zip(&g.w)
                    .map(|(d, w)| w * d * d)
                    .sum::<f64>()
        })
        .collect();
    let el = Elastica { beam, g, stiffness };
    let h = every / steps_per_sample as f64;
    let (mut q, mut qd) = (vec![0.0; modes], vec![0.0; modes]);
    let samples = (duration / every).round() as usize;
    let mut out = vec![(0.0, T::default())];
    let axpy = |x: &[f64], a: f64, y: &[f64]| -> Vec<f64> {
        x.iter().zip(y).map(|(x, y)| x + a * y).collect()
    };
    let mut step = 0usize;
    for k in 1..=samples {
        while step < k * steps_per_sample {
            let t = step as f64 * h;
            let (k1q, k1v) = el.rhs(t, &q, &qd)?;
            let (k2q, k2v) = el.rhs(
                t + h / 2.0,
                &axpy(&q, h / 2.0, &k1q),
                &axpy(&qd, h / 2.0, &k1v),
            )?;
            let (k3q, k3v) = el.rhs(
                t + h / 2.0,
                &axpy(&q, h / 2.0, &k2q),
                &axpy(&qd, h / 2.0, &k2v),
            )?;
            let (k4q, k4v) = el.rhs(t + h, &axpy(&q, h, &k3q), &axpy(&qd, h, &k3v))?;
            for m in 0..modes {
                q[m] += h / 6.0 * (k1q[m] + 2.0 * k2q[m] + 2.0 * k3q[m] + k4q[m]);
                qd[m] += h / 6.0 * (k1v[m] + 2.0 * k2v[m] + 2.0 * k3v[m] + k4v[m]);
            }
            step += 1;
        }
        if !el.tip(&q).is_finite() {
            return Err(format!("the elastica blew up at t = {}", k as f64 * every));
        }
        out.push((k as f64 * every, observe(&el, &q)));
    }
    Ok(out)
}
