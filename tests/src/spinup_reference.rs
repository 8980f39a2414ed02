//! Independent reference for the spin-up of Kane, Ryan & Banerjee (1987): the linear
//! centrifugally stiffened beam on a hub whose angle θ(t) is prescribed,
//!
//!   ρ(v̈ + xθ̈ − vθ̇²) + EI v'''' − (T v')' = 0,   T = ρθ̇²(L² − x²)/2,
//!   v(0) = v'(0) = 0,   v''(L) = 0,   EI v'''(L) − T(L) v'(L) = 0,
//!
//! (no payload: T(L) = 0, so the tip conditions are those of a free end). It shares no code
//! with the model: space by Galerkin on the weak form written out here, with trial
//! functions whose second derivatives are the Legendre polynomials (a different basis from
//! the model's eigenfunctions, and a bending stiffness that is diagonal), quadrature by
//! Gauss–Legendre nodes computed here; time by the two-stage Gauss–Legendre method (order 4,
//! A-stable, no numerical dissipation), written here for the linear second-order system
//! q̈ = (A₀ + θ̇²A₁) q − θ̈ b. Chebyshev collocation was tried first: its free-end
//! conditions leave spurious complex eigenvalues (|Im λ| ~ 1e7 at N = 24) that blow any
//! time integration up. Being linear, each implicit step is one solve of 2n unknowns.
//! Convergence in n and in the step is shown by `tests/tests/spinup.rs`.

use std::f64::consts::PI;

use crate::rotating_reference::Lu;

/// The beam and the hub's spin-up θ̇ = (Ω/Ts)(t − (Ts/2π) sin(2πt/Ts)) for t < Ts, Ω after.
#[derive(Clone, Copy, Debug)]
pub struct SpinupBeam {
    /// In-plane bending stiffness E I_z.
    pub ei: f64,
    /// Mass per unit length.
    pub rho: f64,
    pub length: f64,
    /// The final spin rate Ω_s.
    pub omega: f64,
    /// The spin-up time T_s.
    pub ts: f64,
}

impl SpinupBeam {
    /// The beam of `scenes/spinup.toml` (Kane, Ryan & Banerjee 1987: L = 10 m,
    /// ρ = 1.2 kg/m, EI = 14000 N m², no payload, Ts = 15 s) spun up to `omega`.
    pub fn kane_ryan_banerjee(omega: f64) -> Self {
        SpinupBeam {
            ei: 7.0e10 * 2.0e-7,
            rho: 1.2,
            length: 10.0,
            omega,
            ts: 15.0,
        }
    }

    /// (θ̇, θ̈) at `t`, from the profile's closed form.
    pub fn hub(&self, t: f64) -> (f64, f64) {
        if t < self.ts {
            let a = 2.0 * PI * t / self.ts;
            let k = self.omega / self.ts;
            (
                k * (t - self.ts / (2.0 * PI) * a.sin()),
                k * (1.0 - a.cos()),
            )
        } else {
            (self.omega, 0.0)
        }
    }
}

type Mat = Vec<Vec<f64>>;

/// Legendre P₀..P_{n}(ξ) by the three-term recurrence.
pub(crate) fn legendre(n: usize, xi: f64) -> Vec<f64> {
    let mut p = vec![1.0, xi];
    for k in 1..n {
        let kf = k as f64;
        p.push(((2.0 * kf + 1.0) * xi * p[k] - kf * p[k - 1]) / (kf + 1.0));
    }
    p.truncate(n + 1);
    p
}

/// Gauss–Legendre nodes and weights on [−1, 1]: Newton on P_n from the Chebyshev-like
/// guesses cos(π(k − ¼)/(n + ½)), P_n' from (1 − ξ²)P_n' = n(P_{n−1} − ξP_n).
pub(crate) fn gauss(n: usize) -> Vec<(f64, f64)> {
    (1..=n)
        .map(|k| {
            let mut xi = (PI * (k as f64 - 0.25) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let p = legendre(n, xi);
                dp = n as f64 * (p[n - 1] - xi * p[n]) / (1.0 - xi * xi);
                let step = p[n] / dp;
                xi -= step;
                if step.abs() < 1e-16 {
                    break;
                }
            }
            (xi, 2.0 / ((1.0 - xi * xi) * dp * dp))
        })
        .collect()
}

/// Trial function k and its first two ξ-derivatives: Φ_k'' = P_k, Φ_k(−1) = Φ_k'(−1) = 0
/// (clamped at the root ξ = −1). With ∫₋₁^ξ P_m = (P_{m+1} − P_{m−1})/(2m + 1) (m ≥ 1),
/// Φ_k = [(P_{k+2} − P_k)/(2k + 3) − (P_k − P_{k−2})/(2k − 1)]/(2k + 1) for k ≥ 2.
/// The bending stiffness ∫Φ_i''Φ_j'' is then diagonal, and the mass well conditioned.
fn trial(k: usize, p: &[f64], xi: f64) -> [f64; 3] {
    match k {
        0 => [0.5 * (xi + 1.0).powi(2), xi + 1.0, 1.0],
        1 => [
            (xi.powi(3) / 3.0 - xi) / 2.0 - 1.0 / 3.0,
            (xi * xi - 1.0) / 2.0,
            xi,
        ],
        _ => {
            let kf = k as f64;
            [
                ((p[k + 2] - p[k]) / (2.0 * kf + 3.0) - (p[k] - p[k - 2]) / (2.0 * kf - 1.0))
                    / (2.0 * kf + 1.0),
                (p[k + 1] - p[k - 1]) / (2.0 * kf + 1.0),
                p[k],
            ]
        }
    }
}

fn matvec(a: &Mat, x: &[f64]) -> Vec<f64> {
    a.iter()
        .map(|r| r.iter().zip(x).map(|(a, b)| a * b).sum())
        .collect()
}

/// The semi-discrete system q̈ = (A₀ + θ̇² A₁) q − θ̈ b, and the row that gives the tip
/// deflection from q.
struct Semidiscrete {
    a0: Mat,
    a1: Mat,
    load: Vec<f64>,
    tip: Vec<f64>,
}

/// Galerkin on the weak form of the stiffened beam,
/// ∫ρv̈δv + ∫EI v''δv'' + ∫T v'δv' − θ̇²∫ρvδv = −θ̈∫ρxδv, with `n` trial functions and
/// Gauss–Legendre quadrature exact for every product (n + 8 points).
fn semidiscrete(beam: &SpinupBeam, n: usize) -> Result<Semidiscrete, String> {
    let l = beam.length;
    let j = 0.5 * l;
    // φ(x) = J² Φ(ξ), x = J(1 + ξ): φ'' = Φ''(ξ), φ' = J Φ'(ξ).
    let (mut m, mut k, mut kt) = (
        vec![vec![0.0; n]; n],
        vec![vec![0.0; n]; n],
        vec![vec![0.0; n]; n],
    );
    let mut f = vec![0.0; n];
    for (xi, w) in gauss(n + 8) {
        let p = legendre(n + 2, xi);
        let x = j * (1.0 + xi);
        let w = w * j;
        let phi: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let t = trial(i, &p, xi);
                [j * j * t[0], j * t[1], t[2]]
            })
            .collect();
        for a in 0..n {
            f[a] += w * beam.rho * x * phi[a][0];
            for b in 0..n {
                m[a][b] += w * beam.rho * phi[a][0] * phi[b][0];
                k[a][b] += w * beam.ei * phi[a][2] * phi[b][2];
                kt[a][b] += w * beam.rho * 0.5 * (l * l - x * x) * phi[a][1] * phi[b][1];
            }
        }
    }
    let p1 = legendre(n + 2, 1.0);
    let tip = (0..n).map(|i| j * j * trial(i, &p1, 1.0)[0]).collect();
    let lu = Lu::new(m.clone()).ok_or("singular mass matrix")?;
    // Columns of M⁻¹K and M⁻¹K_T.
    let solve_cols = |a: &Mat| -> Mat {
        let cols: Vec<Vec<f64>> = (0..n)
            .map(|c| lu.solve(&(0..n).map(|r| a[r][c]).collect::<Vec<_>>()))
            .collect();
        (0..n)
            .map(|r| (0..n).map(|c| cols[c][r]).collect())
            .collect()
    };
    let (mk, mkt) = (solve_cols(&k), solve_cols(&kt));
    let a0 = mk.iter().map(|r| r.iter().map(|v| -v).collect()).collect();
    // −M⁻¹(K_T − M) = I − M⁻¹K_T: the tension stiffens, the centripetal term softens.
    let a1 = (0..n)
        .map(|r| {
            (0..n)
                .map(|c| if r == c { 1.0 } else { 0.0 } - mkt[r][c])
                .collect()
        })
        .collect();
    Ok(Semidiscrete {
        a0,
        a1,
        load: lu.solve(&f),
        tip,
    })
}

/// The tip deflection v(L, t) at t = k·`every` for k = 0, 1, …, up to `duration`, with
/// `points` trial functions and `steps_per_sample` Gauss steps per sample.
pub fn tip_history(
    beam: &SpinupBeam,
    points: usize,
    duration: f64,
    every: f64,
    steps_per_sample: usize,
) -> Result<Vec<(f64, f64)>, String> {
    if !(4..=20).contains(&points) {
        return Err(format!(
            "4 to 20 trial functions (the mass matrix conditioning grows as n⁸), got {points}"
        ));
    }
    if !(every > 0.0 && duration > 0.0 && steps_per_sample > 0) {
        return Err(format!(
            "need every > 0, duration > 0 and steps_per_sample > 0 (got {every}, {duration}, {steps_per_sample})"
        ));
    }
    let sd = semidiscrete(beam, points)?;
    let n = sd.load.len();
    let h = every / steps_per_sample as f64;
    // Gauss–Legendre, two stages: c = 1/2 ∓ √3/6; a² (the stage matrix squared) enters
    // because the velocity stages are eliminated.
    let r = 3f64.sqrt() / 6.0;
    let c = [0.5 - r, 0.5 + r];
    let a = [[0.25, 0.25 - r], [0.25 + r, 0.25]];
    let mut a2 = [[0.0; 2]; 2];
    for i in 0..2 {
        for k in 0..2 {
            a2[i][k] = (0..2).map(|j| a[i][j] * a[j][k]).sum();
        }
    }
    let mut q = vec![0.0; n];
    let mut v = vec![0.0; n];
    let samples = (duration / every).round() as usize;
    let tip = |q: &[f64]| -> f64 { sd.tip.iter().zip(q).map(|(a, b)| a * b).sum() };
    let mut out = vec![(0.0, tip(&q))];
    let mut step = 0usize;
    for k in 1..=samples {
        while step < k * steps_per_sample {
            let t0 = step as f64 * h;
            // Stage velocity derivatives K_i: K_i − h² A_i Σ_k a²_ik K_k = A_i(q + h c_i v) − θ̈_i x.
            let mut sys = vec![vec![0.0; 2 * n]; 2 * n];
            let mut rhs = vec![0.0; 2 * n];
            for i in 0..2 {
                let (w, acc) = beam.hub(t0 + c[i] * h);
                let ai: Mat = (0..n)
                    .map(|r| (0..n).map(|m| sd.a0[r][m] + w * w * sd.a1[r][m]).collect())
                    .collect();
                let arg: Vec<f64> = (0..n).map(|m| q[m] + h * c[i] * v[m]).collect();
                let f = matvec(&ai, &arg);
                for rr in 0..n {
                    rhs[i * n + rr] = f[rr] - acc * sd.load[rr];
                    sys[i * n + rr][i * n + rr] += 1.0;
                    for kk in 0..2 {
                        for m in 0..n {
                            sys[i * n + rr][kk * n + m] -= h * h * a2[i][kk] * ai[rr][m];
                        }
                    }
                }
            }
            let lu = Lu::new(sys).ok_or("singular Gauss stage system")?;
            let kv = lu.solve(&rhs);
            // q' = v: K^q_i = v + h Σ_j a_ij K_j; both weights 1/2.
            for m in 0..n {
                let kq: f64 = (0..2)
                    .map(|i| v[m] + h * (a[i][0] * kv[m] + a[i][1] * kv[n + m]))
                    .sum();
                q[m] += 0.5 * h * kq;
                v[m] += 0.5 * h * (kv[m] + kv[n + m]);
            }
            step += 1;
        }
        let y = tip(&q);
        if !y.is_finite() {
            return Err(format!("the reference blew up at t = {}", k as f64 * every));
        }
        out.push((k as f64 * every, y));
    }
    Ok(out)
}
