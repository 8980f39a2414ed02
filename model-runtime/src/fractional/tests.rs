//! Checks against values that do not come from this module: closed forms (erfc, Γ ratios,
//! Mittag-Leffler series), the Bagley–Torvik polynomial solutions, and each method's
//! theoretical convergence order.
#![allow(clippy::excessive_precision)] // literature values are quoted as printed

use super::*;

const GOLDEN: f64 = 0.618_033_988_749_894_9;

/// Exact D^α y = −y, y(0) = 1 for α = 1/2: E_{1/2}(−√t) = e^t erfc(√t).
fn relaxation_half_exact(t: f64) -> f64 {
    t.exp() * libm::erfc(t.sqrt())
}

/// E_α(−t^α) by its power series (fine for t^α ≲ 3: all terms below 10 in size).
fn mittag_leffler_relaxation(alpha: f64, t: f64) -> f64 {
    let z = -t.powf(alpha);
    let mut sum = 0.0;
    let mut zk = 1.0;
    for k in 0..170 {
        let term = zk / libm::tgamma(alpha * k as f64 + 1.0);
        sum += term;
        if k > 10 && term.abs() < 1e-18 {
            break;
        }
        zk *= z;
    }
    sum
}

/// Implicit solve of D^α y = λ y on `grid` with y(t0) = 1, through the affine split
/// evaluate(t, y) = w(t) y + evaluate(t, 0). At grid points this is the L2 scheme itself.
fn relax(op: &mut dyn FractionalOperator, grid: &[f64], lambda: f64) -> Vec<f64> {
    op.reset(grid[0], &[1.0]).unwrap();
    let mut ys = vec![1.0];
    let mut r = [0.0];
    for &t in &grid[1..] {
        op.evaluate(t, &[0.0], &mut r).unwrap();
        let w = op.diagonal_weight(t).unwrap();
        let y = r[0] / (lambda - w);
        op.accept(t, &[y]).unwrap();
        ys.push(y);
    }
    ys
}

/// t_j = T (j/N)^r.
fn graded(t_end: f64, n: usize, r: f64) -> Vec<f64> {
    (0..=n)
        .map(|j| t_end * (j as f64 / n as f64).powf(r))
        .collect()
}

fn uniform(t_end: f64, n: usize) -> Vec<f64> {
    graded(t_end, n, 1.0)
}

/// Uniform grid with each interior node moved by up to ±0.3 h (quasi-random), so step
/// ratios vary between about 0.4 and 2.5 from step to step.
fn jittered(t_end: f64, n: usize) -> Vec<f64> {
    let h = t_end / n as f64;
    (0..=n)
        .map(|j| {
            if j == 0 || j == n {
                j as f64 * h
            } else {
                let phase = (j as f64 * GOLDEN).fract() - 0.5;
                (j as f64 + 0.6 * phase) * h
            }
        })
        .collect()
}

/// Smoothly varying steps, t_j = T g(j/N) with g(s) = (e^(2s) − 1)/(e² − 1): ratio of
/// largest to smallest step e².
fn stretched(t_end: f64, n: usize) -> Vec<f64> {
    let e2 = 2f64.exp_m1();
    (0..=n)
        .map(|j| t_end * (2.0 * j as f64 / n as f64).exp_m1() / e2)
        .collect()
}

fn soe(alpha: f64, dim: usize, min_step: f64, horizon: f64, tol: f64) -> SoeCaputo {
    SoeCaputo::new(alpha, dim, min_step, horizon, tol).unwrap()
}

fn min_step(grid: &[f64]) -> f64 {
    grid.windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min)
}

fn order(e_coarse: f64, e_fine: f64) -> f64 {
    (e_coarse / e_fine).log2()
}

#[test]
fn gamma_from_libm_matches_known_values() {
    let pi = std::f64::consts::PI;
    let known = [
        (0.5, pi.sqrt()),
        (1.5, pi.sqrt() / 2.0),
        (1.0 / 3.0, 2.678_938_534_707_747_6),
        (0.25, 3.625_609_908_221_908_3),
        (0.1, 9.513_507_698_668_731_8),
        (2.0 / 3.0, 1.354_117_939_426_400_4),
        (1.9, 0.961_765_831_907_386_6),
    ];
    for (x, g) in known {
        let rel = (libm::tgamma(x) - g).abs() / g;
        assert!(rel < 3e-16 * 4.0, "Γ({x}): relative error {rel:e}");
    }
}

#[test]
fn exact_relaxation_values_are_the_literature_ones() {
    assert!((relaxation_half_exact(1.0) - 0.427_583_576_155_807_0).abs() < 1e-15);
    assert!((relaxation_half_exact(10.0) - 0.170_577_718_325_972_7).abs() < 1e-15);
    assert!((mittag_leffler_relaxation(0.5, 1.0) - 0.427_583_576_155_807_0).abs() < 1e-14);
}

#[test]
fn soe_kernel_meets_tolerance_on_an_independent_grid() {
    let cases = [
        (0.5, 1e-4, 20.0, 1e-8),
        (0.1, 1e-6, 100.0, 1e-10),
        (0.9, 1e-3, 1e3, 1e-6),
        (0.3, 1e-8, 10.0, 1e-12),
        (0.7, 1e-5, 1e5, 1e-13),
        (0.02, 1e-4, 10.0, 1e-8),
        (0.98, 1e-4, 10.0, 1e-8),
    ];
    for (alpha, delta, big_t, tol) in cases {
        let k = SoeKernel::new(alpha, delta, big_t, tol).unwrap();
        assert!(k.weights().iter().all(|&w| w > 0.0));
        assert!(k.exponents().iter().all(|&l| l >= 0.0));
        // 300 samples per unit of ln u, offset from the construction grid.
        let span = (big_t / delta).ln();
        let n = (300.0 * span) as usize;
        let gamma = libm::tgamma(1.0 - alpha);
        let mut worst: f64 = 0.0;
        for j in 0..=n {
            let u = delta * (span * (j as f64 + GOLDEN * (j < n) as u8 as f64) / n as f64).exp();
            let exact = u.powf(-alpha) / gamma;
            worst = worst.max((k.value(u) - exact).abs() / exact);
        }
        println!(
            "SOE α={alpha} δ={delta:e} T={big_t:e} tol={tol:e}: K={} reported {:.3e}, dense max {worst:.3e}",
            k.len(),
            k.achieved_error()
        );
        assert!(worst <= tol, "dense-grid error {worst:e} above tol {tol:e}");
        assert!(k.achieved_error() <= tol);
        assert!(
            worst <= 1.1 * k.achieved_error() + 1e-15,
            "reported error is not the max"
        );
    }
}

/// x(t) = 1 + t − t³/3 + t⁴/8 + t⁵/20, D^α x = Σ c_m m!/Γ(m+1−α) t^(m−α).
fn smooth_signal(t: f64) -> f64 {
    1.0 + t - t.powi(3) / 3.0 + t.powi(4) / 8.0 + t.powi(5) / 20.0
}

fn smooth_signal_caputo(alpha: f64, t: f64) -> f64 {
    let terms = [(1, 1.0), (3, -1.0 / 3.0), (4, 1.0 / 8.0), (5, 1.0 / 20.0)];
    terms
        .iter()
        .map(|&(m, c)| {
            let mf = m as f64;
            c * libm::tgamma(mf + 1.0) / libm::tgamma(mf + 1.0 - alpha) * t.powf(mf - alpha)
        })
        .sum()
}

/// Error of D^α x at the end point and at a stage time inside a further step, history fed
/// with exact values.
fn smooth_errors(op: &mut dyn FractionalOperator, grid: &[f64]) -> (f64, f64) {
    let alpha = op.alpha();
    op.reset(grid[0], &[smooth_signal(grid[0])]).unwrap();
    for &t in &grid[1..] {
        op.accept(t, &[smooth_signal(t)]).unwrap();
    }
    let t_end = grid[grid.len() - 1];
    let mut out = [0.0];
    op.evaluate(t_end, &[smooth_signal(t_end)], &mut out)
        .unwrap();
    let e_grid = (out[0] - smooth_signal_caputo(alpha, t_end)).abs();
    let h = t_end - grid[grid.len() - 2];
    let ts = t_end + 0.37 * h;
    op.evaluate(ts, &[smooth_signal(ts)], &mut out).unwrap();
    let e_stage = (out[0] - smooth_signal_caputo(alpha, ts)).abs();
    (e_grid, e_stage)
}

#[test]
fn smooth_signal_order_is_three_minus_alpha_on_uniform_and_stretched_grids() {
    for alpha in [0.3, 0.5, 0.8] {
        for (name, make) in [
            ("uniform", uniform as fn(f64, usize) -> Vec<f64>),
            ("stretched", stretched),
        ] {
            let ns = [32, 64, 128, 256];
            let mut errs_ref = Vec::new();
            let mut errs_soe = Vec::new();
            for &n in &ns {
                let g = make(1.0, n);
                let mut r = FullMemoryCaputo::new(alpha, 1).unwrap();
                errs_ref.push(smooth_errors(&mut r, &g));
                let mut s = soe(alpha, 1, min_step(&g), 1.1, 1e-13);
                errs_soe.push(smooth_errors(&mut s, &g));
            }
            for (method, errs) in [("full memory", &errs_ref), ("SOE", &errs_soe)] {
                let k = errs.len() - 1;
                let p_grid = order(errs[k - 1].0, errs[k].0);
                let p_stage = order(errs[k - 1].1, errs[k].1);
                println!(
                    "smooth x, α={alpha}, {name}, {method}: errors {:?}, order at grid point {p_grid:.3} (theory {:.2}), at a stage {p_stage:.3}",
                    errs.iter().map(|e| format!("{:.2e}", e.0)).collect::<Vec<_>>(),
                    3.0 - alpha
                );
                assert!(
                    (p_grid - (3.0 - alpha)).abs() <= 0.3,
                    "{method} {name}: {p_grid}"
                );
                // Inside a step the error is also O(h^(3−α)) but two terms of opposite sign
                // make the observed order approach 3 − α only slowly: bound it instead.
                for e in errs.iter() {
                    assert!(
                        e.1 <= e.0,
                        "{method} {name}: stage error {:e} > grid error {:e}",
                        e.1,
                        e.0
                    );
                }
            }
        }
    }
}

#[test]
fn smooth_signal_on_rough_grids_is_as_accurate_as_on_uniform_ones() {
    // Step ratios jumping between ~0.4 and ~2.5 every step: no loss beyond a constant.
    for alpha in [0.3, 0.5, 0.8] {
        for n in [64, 256] {
            let mut a = FullMemoryCaputo::new(alpha, 1).unwrap();
            let (eu, su) = smooth_errors(&mut a, &uniform(1.0, n));
            let g = jittered(1.0, n);
            let mut b = FullMemoryCaputo::new(alpha, 1).unwrap();
            let (ej, sj) = smooth_errors(&mut b, &g);
            let mut c = soe(alpha, 1, min_step(&g), 1.1, 1e-13);
            let (es, ss) = smooth_errors(&mut c, &g);
            println!("smooth x, α={alpha}, N={n}: uniform {eu:.2e}/{su:.2e}, jittered {ej:.2e}/{sj:.2e}, jittered SOE {es:.2e}/{ss:.2e} (grid point/stage)");
            let bound = 4.0 * (1.0 / n as f64).powf(3.0 - alpha);
            for e in [eu, su, ej, sj, es, ss] {
                assert!(e < bound, "{e:e} vs C h^(3−α) = {bound:e}");
            }
        }
    }
}

#[test]
fn relaxation_half_hits_the_erfc_values_with_both_methods() {
    // Graded on [0, 1] (r = 3 ≥ 3 − α restores the full order at positive times), uniform
    // with the last graded step after that.
    let mut grid = graded(1.0, 640, 3.0);
    let h = 1.0 - grid[639];
    let mut t = 1.0;
    while t < 10.0 - 1e-9 {
        t = (t + h).min(10.0);
        grid.push(t);
    }
    let i1 = 640;
    let i10 = grid.len() - 1;
    let mut r = FullMemoryCaputo::new(0.5, 1).unwrap();
    let yr = relax(&mut r, &grid, -1.0);
    let mut s = soe(0.5, 1, min_step(&grid), 10.0, 1e-10);
    let ys = relax(&mut s, &grid, -1.0);
    for (name, y) in [("full memory", &yr), ("SOE", &ys)] {
        let e1 = (y[i1] - 0.427_583_576_155_807_0).abs();
        let e10 = (y[i10] - 0.170_577_718_325_972_7).abs();
        println!(
            "relaxation α=1/2, {name}: |y(1) − exact| = {e1:.2e}, |y(10) − exact| = {e10:.2e} ({} steps)",
            grid.len() - 1
        );
        // C h^(3−α) with the measured constant of the convergence study (≈ 0.1 at t = 1).
        assert!(e1 < 2e-7 && e10 < 2e-7, "{name}: {e1:e} {e10:e}");
    }
    assert!((yr[i10] - ys[i10]).abs() < 1e-9);
}

#[test]
fn relaxation_order_is_min_of_grading_and_three_minus_alpha() {
    // Solutions E_α(−t^α) behave like 1 − t^α/Γ(1+α): the L2 scheme's pointwise error at
    // t = 1 on t_j = (j/N)^r is O(N^(−min(r, 3−α))) (Kopteva 2021).
    for alpha in [0.3, 0.5, 0.7] {
        let exact = mittag_leffler_relaxation(alpha, 1.0);
        for r in [1.0f64, 2.0, 3.0] {
            let theory = r.min(3.0 - alpha);
            let mut e_ref = Vec::new();
            let mut e_soe = Vec::new();
            for n in [160, 320, 640] {
                let g = graded(1.0, n, r);
                let mut op = FullMemoryCaputo::new(alpha, 1).unwrap();
                e_ref.push((relax(&mut op, &g, -1.0)[n] - exact).abs());
                let mut s = soe(alpha, 1, min_step(&g), 1.0, 1e-12);
                e_soe.push((relax(&mut s, &g, -1.0)[n] - exact).abs());
            }
            for (method, e) in [("full memory", &e_ref), ("SOE", &e_soe)] {
                let p = order(e[1], e[2]);
                println!(
                    "relaxation α={alpha}, r={r}, {method}: errors {:.2e} {:.2e} {:.2e}, order {p:.3} (theory {theory:.2})",
                    e[0], e[1], e[2]
                );
                assert!((p - theory).abs() <= 0.3, "{method} α={alpha} r={r}: {p}");
            }
        }
    }
}

/// Trapezoidal rule for y'' + D^(3/2) y + y = f written as y' = z, z' = f − D^(1/2) z − y
/// (Caputo D^(3/2) y = D^(1/2) y' because D^(3/2) y = I^(1/2) y''). The fractional term is
/// taken at both ends of each step; the new end is implicit through the diagonal weight.
fn bagley_torvik(
    op: &mut dyn FractionalOperator,
    f: impl Fn(f64) -> f64,
    y0: f64,
    z0: f64,
    grid: &[f64],
    riemann_liouville: bool,
) -> Vec<f64> {
    // RL emulation (for the test that shows Caputo is used): D_RL z = D_C z + z(0) t^(−1/2)/Γ(1/2).
    let rl = |t: f64| {
        if riemann_liouville {
            z0 / (std::f64::consts::PI * (t - grid[0])).sqrt()
        } else {
            0.0
        }
    };
    op.reset(grid[0], &[z0]).unwrap();
    let (mut y, mut z) = (y0, z0);
    let mut d = [0.0];
    op.evaluate(grid[0], &[z], &mut d).unwrap();
    let mut g = f(grid[0]) - d[0] - y; // z'(t0) (the RL term is infinite there; it is integrable and
                                       // the first step below uses only its end value)
    let mut ys = vec![y];
    for w in grid.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let h = t1 - t0;
        op.evaluate(t1, &[0.0], &mut d).unwrap();
        let wt = op.diagonal_weight(t1).unwrap();
        let r = d[0] + rl(t1);
        // y1 = y + h/2 (z + z1); z1 = z + h/2 (g + f1 − (wt z1 + r) − y1)
        let z1 =
            (z + 0.5 * h * (g + f(t1) - r - y - 0.5 * h * z)) / (1.0 + 0.5 * h * wt + 0.25 * h * h);
        let y1 = y + 0.5 * h * (z + z1);
        g = f(t1) - (wt * z1 + r) - y1;
        op.accept(t1, &[z1]).unwrap();
        y = y1;
        z = z1;
        ys.push(y);
    }
    ys
}

#[test]
fn bagley_torvik_t_squared_is_reproduced() {
    let f = |t: f64| t * t + 2.0 + 4.0 * (t / std::f64::consts::PI).sqrt();
    let grid = jittered(5.0, 500);
    let mut r = FullMemoryCaputo::new(0.5, 1).unwrap();
    let mut s = soe(0.5, 1, min_step(&grid), 5.0, 1e-12);
    for (name, op) in [
        ("full memory", &mut r as &mut dyn FractionalOperator),
        ("SOE", &mut s),
    ] {
        let ys = bagley_torvik(op, f, 0.0, 0.0, &grid, false);
        let err = ys
            .iter()
            .zip(&grid)
            .map(|(y, t)| (y - t * t).abs())
            .fold(0.0, f64::max);
        println!("Bagley–Torvik y = t², {name}: max error {err:.2e}");
        // The scheme is exact for this solution (z = 2t is linear): only round-off remains.
        assert!(err < 1e-10, "{name}: {err:e}");
    }
}

#[test]
fn bagley_torvik_one_plus_t_shows_the_caputo_form() {
    let f = |t: f64| 1.0 + t;
    let grid = uniform(4.0, 400);
    for caputo in [true, false] {
        let mut r = FullMemoryCaputo::new(0.5, 1).unwrap();
        let ys = bagley_torvik(&mut r, f, 1.0, 1.0, &grid, !caputo);
        let err = ys
            .iter()
            .zip(&grid)
            .map(|(y, t)| (y - (1.0 + t)).abs())
            .fold(0.0, f64::max);
        println!(
            "Bagley–Torvik y = 1 + t with the {} form: max error {err:.2e}",
            if caputo {
                "Caputo"
            } else {
                "Riemann–Liouville"
            }
        );
        if caputo {
            assert!(err < 1e-12, "{err:e}");
        } else {
            // D_RL^(1/2) of the constant 1 is 1/√(πt) ≠ 0: the RL model has another solution.
            assert!(err > 1e-2, "{err:e}");
        }
    }
    // Directly: a constant history has zero Caputo derivative under both operators.
    let mut s = soe(0.5, 2, 1e-2, 10.0, 1e-10);
    let mut r = FullMemoryCaputo::new(0.5, 2).unwrap();
    for op in [&mut s as &mut dyn FractionalOperator, &mut r] {
        op.reset(0.0, &[1.0, -3.0]).unwrap();
        let mut out = [1.0; 2];
        for j in 1..200 {
            op.accept(0.05 * j as f64, &[1.0, -3.0]).unwrap();
        }
        op.evaluate(10.0, &[1.0, -3.0], &mut out).unwrap();
        assert_eq!(out, [0.0, 0.0]);
    }
}

#[test]
fn bagley_torvik_nonpolynomial_converges_at_second_order() {
    // y = t⁴: z = 4t³, D^(1/2) z = 24/Γ(7/2) t^(5/2); the trapezoidal rule limits the order to 2.
    let c = 24.0 / libm::tgamma(3.5);
    let f = |t: f64| 12.0 * t * t + c * t.powf(2.5) + t.powi(4);
    let mut e_ref = Vec::new();
    let mut e_soe = Vec::new();
    for n in [40, 80, 160] {
        let g = jittered(1.0, n);
        let mut r = FullMemoryCaputo::new(0.5, 1).unwrap();
        e_ref.push((bagley_torvik(&mut r, f, 0.0, 0.0, &g, false)[n] - 1.0).abs());
        let mut s = soe(0.5, 1, min_step(&g), 1.0, 1e-12);
        e_soe.push((bagley_torvik(&mut s, f, 0.0, 0.0, &g, false)[n] - 1.0).abs());
    }
    for (method, e) in [("full memory", &e_ref), ("SOE", &e_soe)] {
        let p = order(e[1], e[2]);
        println!(
            "Bagley–Torvik y = t⁴, {method}: errors {:.2e} {:.2e} {:.2e}, order {p:.3} (theory 2)",
            e[0], e[1], e[2]
        );
        assert!((p - 2.0).abs() <= 0.3, "{method}: {p}");
    }
}

#[test]
fn soe_tracks_full_memory_on_variable_steps_and_vectors() {
    // Three decoupled relaxations D^α y_i = λ_i y_i with steps varying by up to 4×.
    let alpha = 0.6;
    let lambdas = [-0.5, -2.0, -10.0];
    let mut grid = vec![0.0];
    let mut t = 0.0;
    let mut j = 0usize;
    while t < 30.0 {
        j += 1;
        let h = 0.005 * (1.0 + 3.0 * (j as f64 * GOLDEN).fract());
        t = (t + h).min(30.0);
        grid.push(t);
    }
    let tol = 1e-9;
    let mut r = FullMemoryCaputo::new(alpha, 3).unwrap();
    let mut s = soe(alpha, 3, 0.005, 30.0, tol);
    let mut worst: f64 = 0.0;
    for op in [&mut r as &mut dyn FractionalOperator, &mut s] {
        op.reset(0.0, &[1.0; 3]).unwrap();
    }
    let (mut dr, mut ds) = ([0.0; 3], [0.0; 3]);
    for &t in &grid[1..] {
        r.evaluate(t, &[0.0; 3], &mut dr).unwrap();
        s.evaluate(t, &[0.0; 3], &mut ds).unwrap();
        let wr = r.diagonal_weight(t).unwrap();
        let ws = s.diagonal_weight(t).unwrap();
        assert_eq!(wr, ws);
        let yr: Vec<f64> = (0..3).map(|i| dr[i] / (lambdas[i] - wr)).collect();
        let ys: Vec<f64> = (0..3).map(|i| ds[i] / (lambdas[i] - ws)).collect();
        for i in 0..3 {
            worst = worst.max((yr[i] - ys[i]).abs());
        }
        r.accept(t, &yr).unwrap();
        s.accept(t, &ys).unwrap();
    }
    println!(
        "variable steps, 3 components, {} steps: max |SOE − full memory| = {worst:.2e} (kernel error {:.2e}, K = {})",
        grid.len() - 1,
        s.kernel_error_bound(),
        s.soe_kernel().len()
    );
    // History error ≤ ε_K ∫ k|y'| ≤ ε_K · (total variation of y ≤ 1) · k-weight ≲ a few ε_K.
    assert!(worst <= 10.0 * tol, "{worst:e}");
}

#[test]
fn soe_cost_and_memory_do_not_grow_with_history() {
    let n_steps = 20_000;
    let h = 1e-3;
    let mut s = soe(0.5, 4, h, 20.0, 1e-10);
    s.reset(0.0, &[0.0; 4]).unwrap();
    let mut max_window = 0;
    let mut slots_after_warmup = 0;
    let start = std::time::Instant::now();
    let mut out = [0.0; 4];
    for j in 1..=n_steps {
        let t = j as f64 * h;
        let x = [t.sin(), t.cos(), (2.0 * t).sin(), 0.5];
        s.evaluate(t - 0.5 * h, &x, &mut out).unwrap();
        s.accept(t, &x).unwrap();
        max_window = max_window.max(s.window_points());
        if j == 100 {
            slots_after_warmup = s.allocated_slots();
        }
    }
    let elapsed = start.elapsed();
    println!(
        "SOE: {n_steps} steps, K = {}, window ≤ {max_window} points, {:.2} µs per step (not asserted)",
        s.soe_kernel().len(),
        elapsed.as_secs_f64() * 1e6 / n_steps as f64
    );
    assert!(max_window <= 3);
    assert_eq!(
        s.allocated_slots(),
        slots_after_warmup,
        "storage grew with the history"
    );
    let mut r = FullMemoryCaputo::new(0.5, 1).unwrap();
    for j in 1..=100 {
        r.accept(j as f64, &[0.0]).unwrap();
    }
    assert_eq!(r.history_points(), 101);
}

#[test]
fn soe_steps_shorter_than_min_step_stay_exact() {
    let tol = 1e-10;
    let mut s = soe(0.5, 1, 0.02, 5.0, tol);
    let mut r = FullMemoryCaputo::new(0.5, 1).unwrap();
    let mut grid = vec![0.0];
    for j in 1..=100 {
        grid.push(0.001 * j as f64); // 20 times below δ
    }
    while grid[grid.len() - 1] < 5.0 - 1e-9 {
        let t = grid[grid.len() - 1] + 0.025;
        grid.push(t.min(5.0));
    }
    let yr = relax(&mut r, &grid, -1.0);
    let mut max_window = 0;
    let mut ys = vec![1.0];
    s.reset(0.0, &[1.0]).unwrap();
    let mut d = [0.0];
    for (j, &t) in grid.iter().enumerate().skip(1) {
        s.evaluate(t, &[0.0], &mut d).unwrap();
        let y = d[0] / (-1.0 - s.diagonal_weight(t).unwrap());
        s.accept(t, &[y]).unwrap();
        ys.push(y);
        if j <= 100 {
            max_window = max_window.max(s.window_points());
        }
    }
    let worst = yr
        .iter()
        .zip(&ys)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    println!("steps below δ: window grew to {max_window} points, back to {}; max |SOE − full| = {worst:.2e}", s.window_points());
    assert!(max_window >= 20, "window must cover δ");
    assert!(s.window_points() <= 3);
    assert!(worst < 10.0 * tol);
}

#[test]
fn diagonal_weight_is_the_coefficient_of_the_current_value() {
    let mut r = FullMemoryCaputo::new(0.4, 2).unwrap();
    let mut s = soe(0.4, 2, 0.05, 10.0, 1e-10);
    for op in [&mut r as &mut dyn FractionalOperator, &mut s] {
        op.reset(0.5, &[0.3, -0.2]).unwrap();
        let times = [0.6, 0.75, 0.8, 0.95, 1.2];
        for step in 0..=times.len() {
            let last = op.last_time();
            for theta in [0.0, 0.3, 1.0] {
                let t = last + theta * 0.1;
                let x = [0.1 * t.sin(), 2.0 * t];
                let dx = [1e-3, -2e-3];
                let x2 = [x[0] + dx[0], x[1] + dx[1]];
                let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
                op.evaluate(t, &x, &mut a).unwrap();
                op.evaluate(t, &x2, &mut b).unwrap();
                let w = op.diagonal_weight(t).unwrap();
                for i in 0..2 {
                    let lhs = b[i] - a[i];
                    assert!(
                        (lhs - w * dx[i]).abs() <= 1e-12 * (1.0 + (w * dx[i]).abs()),
                        "step {step} θ {theta}: {lhs} vs {}",
                        w * dx[i]
                    );
                }
                if theta == 0.0 {
                    assert_eq!(w, 0.0);
                } else if step == 0 {
                    // first step is linear: w = τ^(−α)/Γ(2−α)
                    let tau = t - last;
                    let expect = tau.powf(-0.4) / libm::tgamma(1.6);
                    assert!((w - expect).abs() < 1e-13 * expect);
                }
            }
            if step < times.len() {
                let t = times[step];
                op.accept(t, &[0.1 * t.sin(), 2.0 * t]).unwrap();
            }
        }
    }
}

#[test]
fn extrapolated_evaluation_is_evaluation_at_the_extrapolated_value() {
    let mut r = FullMemoryCaputo::new(0.6, 1).unwrap();
    let mut s = soe(0.6, 1, 0.05, 10.0, 1e-10);
    for op in [&mut r as &mut dyn FractionalOperator, &mut s] {
        op.reset(0.0, &[0.2]).unwrap();
        let pts = [(0.1, 0.5), (0.25, 0.1), (0.3, 0.4)];
        for &(t, x) in &pts {
            op.accept(t, &[x]).unwrap();
        }
        let (mut a, mut b) = ([0.0], [0.0]);
        op.evaluate_extrapolated(0.3, &mut a).unwrap();
        op.evaluate(0.3, &[123.0], &mut b).unwrap();
        assert_eq!(a, b);
        // Lagrange extrapolation through the last three points, evaluated at t.
        let t = 0.38;
        let [(t0, x0), (t1, x1), (t2, x2)] = pts;
        let xhat = x0 * (t - t1) * (t - t2) / ((t0 - t1) * (t0 - t2))
            + x1 * (t - t0) * (t - t2) / ((t1 - t0) * (t1 - t2))
            + x2 * (t - t0) * (t - t1) / ((t2 - t0) * (t2 - t1));
        op.evaluate_extrapolated(t, &mut a).unwrap();
        op.evaluate(t, &[xhat], &mut b).unwrap();
        assert!(
            (a[0] - b[0]).abs() < 1e-12 * (1.0 + b[0].abs()),
            "{} vs {}",
            a[0],
            b[0]
        );
    }
}

#[test]
fn damping_derivative_alpha_one_is_kelvin_voigt() {
    let mut d = DampingDerivative::new(1.0, 2, FractionalMethod::FullMemory).unwrap();
    assert!(matches!(d, DampingDerivative::KelvinVoigt { dim: 2 }));
    let mut out = [0.0; 2];
    d.evaluate(0.3, &[1.0, 2.0], &[-4.0, 5.0], &mut out)
        .unwrap();
    assert_eq!(out, [-4.0, 5.0]);
    assert_eq!(
        d.weights(0.3).unwrap(),
        AffineWeights {
            on_x: 0.0,
            on_xdot: 1.0
        }
    );
    d.accept(0.4, &[1.0, 2.0]).unwrap();
    assert_eq!(d.kernel_error_bound(), 0.0);
    assert!(d
        .evaluate(0.3, &[1.0, 2.0], &[f64::NAN, 0.0], &mut out)
        .is_err());

    let method = FractionalMethod::SumOfExponentials {
        min_step: 1e-3,
        horizon: 10.0,
        tolerance: 1e-9,
    };
    let mut f = DampingDerivative::new(0.5, 1, method).unwrap();
    assert_eq!(f.alpha(), 0.5);
    f.reset(0.0, &[0.0]).unwrap();
    f.accept(0.1, &[0.1]).unwrap();
    let w = f.weights(0.2).unwrap();
    assert_eq!(w.on_xdot, 0.0);
    assert!(w.on_x > 0.0);
    assert!(f.kernel_error_bound() > 0.0 && f.kernel_error_bound() <= 1e-9);
}

#[test]
fn invalid_inputs_are_errors_not_panics() {
    for alpha in [0.0, 1.0, -0.5, 1.5, f64::NAN] {
        assert!(matches!(
            FullMemoryCaputo::new(alpha, 1),
            Err(FractionalError::InvalidOrder { .. })
        ));
        assert!(SoeKernel::new(alpha, 1e-3, 1.0, 1e-8).is_err());
    }
    assert!(DampingDerivative::new(1.2, 1, FractionalMethod::FullMemory).is_err());
    assert!(matches!(
        SoeKernel::new(0.5, 0.0, 1.0, 1e-8),
        Err(FractionalError::InvalidParameter { .. })
    ));
    assert!(SoeKernel::new(0.5, 1.0, 0.5, 1e-8).is_err());
    assert!(SoeKernel::new(0.5, 1e-3, f64::INFINITY, 1e-8).is_err());
    assert!(SoeKernel::new(0.5, 1e-3, 1.0, 1e-16).is_err());

    let mut s = soe(0.5, 2, 1e-3, 1.0, 1e-8);
    let mut r = FullMemoryCaputo::new(0.5, 2).unwrap();
    for op in [&mut s as &mut dyn FractionalOperator, &mut r] {
        let mut out = [0.0; 2];
        assert!(matches!(
            op.evaluate(0.1, &[f64::NAN, 0.0], &mut out),
            Err(FractionalError::NonFiniteComponent { index: 0, .. })
        ));
        assert!(matches!(
            op.evaluate(0.1, &[0.0], &mut out),
            Err(FractionalError::DimensionMismatch { .. })
        ));
        assert!(matches!(
            op.evaluate(f64::NAN, &[0.0; 2], &mut out),
            Err(FractionalError::NonFinite { .. })
        ));
        op.accept(0.2, &[1.0, 1.0]).unwrap();
        assert!(matches!(
            op.evaluate(0.1, &[0.0; 2], &mut out),
            Err(FractionalError::TimeBeforeHistory { .. })
        ));
        // The same time again (an integrator landing on t_n within rounding) commits
        // nothing; an earlier one is an error.
        op.accept(0.2 * (1.0 + f64::EPSILON), &[1.0, 1.0]).unwrap();
        assert_eq!(op.last_time(), 0.2);
        assert!(matches!(
            op.accept(0.1, &[1.0, 1.0]),
            Err(FractionalError::NonIncreasingTime { .. })
        ));
        assert!(op.accept(0.3, &[1.0, f64::INFINITY]).is_err());
        assert!(op.reset(0.0, &[0.0]).is_err());
    }
    let mut out = [0.0; 2];
    assert!(matches!(
        s.evaluate(1.5, &[0.0; 2], &mut out),
        Err(FractionalError::BeyondHorizon { .. })
    ));
    assert!(fractional_oscillator_damping_ratio(0.0, 1.0, 0.1, 0.5).is_err());
    assert!(fractional_oscillator_damping_ratio(1.0, 1.0, -0.1, 0.5).is_err());
    assert!(fractional_oscillator_damping_ratio(1.0, 1.0, 0.1, 1.5).is_err());
}

#[test]
fn oscillator_alpha_one_is_the_viscous_result() {
    for (m, k, kappa) in [(2.0, 50.0, 0.01), (1.0, 4.0, 0.3), (0.5, 8.0, 0.45)] {
        let omega = f64::sqrt(k / m);
        let (wd, zeta) = fractional_oscillator_damping_ratio(m, k, kappa, 1.0).unwrap();
        let zeta_exact = kappa * omega / 2.0;
        assert!((zeta - zeta_exact).abs() < 1e-13, "{zeta} vs {zeta_exact}");
        assert!((wd - omega * (1.0 - zeta_exact * zeta_exact).sqrt()).abs() < 1e-12 * omega);
    }
    // κω = 3 > 2: overdamped, no oscillatory root.
    assert!(matches!(
        fractional_oscillator_damping_ratio(1.0, 1.0, 3.0, 1.0),
        Err(FractionalError::NoOscillatoryRoot { .. })
    ));
}

#[test]
fn oscillator_small_kappa_matches_perturbation_theory() {
    // Scaled root σ = s/ω of σ² + ε σ^α + 1 = 0, ε = κ ω^α, expanded about σ = i:
    // σ = i + ε i^(1+α)/2 + ε² (2α − 1) i^(1+2α)/8 + O(ε³). The first-order term gives
    // ζ ≈ κ ω^α sin(απ/2)/2 and ω_d ≈ ω (1 + κ ω^α cos(απ/2)/2).
    let (m, k) = (3.0, 27.0);
    let omega: f64 = 3.0;
    for alpha in [0.3, 0.5, 0.8] {
        let a = alpha * std::f64::consts::FRAC_PI_2;
        let i_pow = |p: f64| {
            let th = p * std::f64::consts::FRAC_PI_2;
            (th.cos(), th.sin())
        };
        let (mut d1z, mut d1w, mut d2z, mut d2w) = (vec![], vec![], vec![], vec![]);
        for kappa in [4e-3, 2e-3] {
            let (wd, zeta) = fractional_oscillator_damping_ratio(m, k, kappa, alpha).unwrap();
            let e = kappa * omega.powf(alpha);
            d1z.push((zeta - e * a.sin() / 2.0).abs());
            d1w.push((wd / omega - (1.0 + e * a.cos() / 2.0)).abs());
            let (r1, i1) = i_pow(1.0 + alpha);
            let (r2, i2) = i_pow(1.0 + 2.0 * alpha);
            let c2 = (2.0 * alpha - 1.0) / 8.0;
            let (re, im) = (
                e * r1 / 2.0 + e * e * c2 * r2,
                1.0 + e * i1 / 2.0 + e * e * c2 * i2,
            );
            d2z.push((zeta + re / re.hypot(im)).abs());
            d2w.push((wd / omega - im).abs());
        }
        let p1z = order(d1z[0], d1z[1]);
        let p1w = order(d1w[0], d1w[1]);
        let p2z = order(d2z[0], d2z[1]);
        let p2w = order(d2w[0], d2w[1]);
        println!(
            "oscillator α={alpha}: first-order remainders ~ κ^{p1z:.3} (ζ), κ^{p1w:.3} (ω_d); second-order remainders ~ κ^{p2z:.3}, κ^{p2w:.3}"
        );
        // First order: remainder at least O(κ²) (for α = 1/2 the ω_d term of order 2 vanishes).
        assert!(p1z > 1.7 && p1w > 1.7);
        assert!(d1z[1] < 0.01 * zeta_first(alpha, omega, 2e-3));
        // Second order: remainder O(κ³).
        assert!(
            (p2z - 3.0).abs() < 0.3 && (p2w - 3.0).abs() < 0.3,
            "{p2z} {p2w}"
        );
    }
}

fn zeta_first(alpha: f64, omega: f64, kappa: f64) -> f64 {
    kappa * omega.powf(alpha) * (alpha * std::f64::consts::FRAC_PI_2).sin() / 2.0
}

/// Bagley–Torvik-type y'' + D^α y' + y = f with y = t⁴ by classical RK4, the fractional
/// term taken at every stage either through `evaluate` (current stage value) or through
/// `evaluate_extrapolated`. Returns the error at t = 1.
fn rk4_fractional_error(alpha: f64, n: usize, extrapolated: bool) -> f64 {
    let c = 24.0 / libm::tgamma(4.0 - alpha);
    let f = |t: f64| 12.0 * t * t + c * t.powf(3.0 - alpha) + t.powi(4);
    let h = 1.0 / n as f64;
    let mut op = soe(alpha, 1, h, 1.0 + 2.0 * h, 1e-13);
    op.reset(0.0, &[0.0]).unwrap();
    let (mut y, mut z) = (0.0f64, 0.0f64);
    let mut d = [0.0];
    let mut t = 0.0;
    for _ in 0..n {
        let mut rhs = |tt: f64, yy: f64, zz: f64| {
            if extrapolated {
                op.evaluate_extrapolated(tt, &mut d).unwrap();
            } else {
                op.evaluate(tt, &[zz], &mut d).unwrap();
            }
            (zz, f(tt) - d[0] - yy)
        };
        let k1 = rhs(t, y, z);
        let k2 = rhs(t + 0.5 * h, y + 0.5 * h * k1.0, z + 0.5 * h * k1.1);
        let k3 = rhs(t + 0.5 * h, y + 0.5 * h * k2.0, z + 0.5 * h * k2.1);
        let k4 = rhs(t + h, y + h * k3.0, z + h * k3.1);
        y += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        z += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        t += h; // accumulated, as integrators do: stage times then miss t_n by rounding
        op.accept(t, &[z]).unwrap();
    }
    (y - t.powi(4)).abs()
}

#[test]
fn explicit_rk4_composes_with_both_stage_treatments() {
    for alpha in [0.2, 0.5, 0.8] {
        let e_x: Vec<f64> = [320, 640, 1280]
            .iter()
            .map(|&n| rk4_fractional_error(alpha, n, true))
            .collect();
        let e_s: Vec<f64> = [320, 640, 1280]
            .iter()
            .map(|&n| rk4_fractional_error(alpha, n, false))
            .collect();
        let p_x = order(e_x[1], e_x[2]);
        let p_s = order(e_s[1], e_s[2]);
        println!(
            "RK4, α={alpha}: extrapolated errors {:.2e} {:.2e} {:.2e} order {p_x:.3} (theory 3−α = {:.2}); stage-value errors {:.2e} {:.2e} {:.2e} order {p_s:.3} (observed law 3−2α = {:.2})",
            e_x[0], e_x[1], e_x[2], 3.0 - alpha, e_s[0], e_s[1], e_s[2], 3.0 - 2.0 * alpha
        );
        // Extrapolated history: a smooth forcing within each step, so RK4 keeps the
        // operator's order 3 − α.
        assert!((p_x - (3.0 - alpha)).abs() <= 0.3, "extrapolated: {p_x}");
        // Stage values enter with weight w ~ (t − t_n)^(−α): order reduction to ≈ 3 − 2α.
        assert!(
            (p_s - (3.0 - 2.0 * alpha)).abs() <= 0.3,
            "stage values: {p_s}"
        );
    }
}

/// max |q| over [50, 100] for q'' + κ D^α q + q = 0, q(0) = 1, q'(0) = 0 by RK4 with step h
/// (None if it blew up).
fn rk4_damped_oscillator(alpha: f64, kappa: f64, h: f64, extrapolated: bool) -> Option<f64> {
    let n = (100.0 / h).round() as usize;
    let mut op = soe(alpha, 1, h, 100.0 + 2.0 * h, 1e-10);
    op.reset(0.0, &[1.0]).unwrap();
    let (mut y, mut z) = (1.0f64, 0.0f64);
    let mut d = [0.0];
    let mut t = 0.0;
    let mut late_max: f64 = 0.0;
    for _ in 0..n {
        let mut rhs = |tt: f64, yy: f64, zz: f64| {
            if extrapolated {
                op.evaluate_extrapolated(tt, &mut d).unwrap();
            } else {
                op.evaluate(tt, &[yy], &mut d).unwrap();
            }
            (zz, -kappa * d[0] - yy)
        };
        let k1 = rhs(t, y, z);
        let k2 = rhs(t + 0.5 * h, y + 0.5 * h * k1.0, z + 0.5 * h * k1.1);
        let k3 = rhs(t + 0.5 * h, y + 0.5 * h * k2.0, z + 0.5 * h * k2.1);
        let k4 = rhs(t + h, y + h * k3.0, z + h * k3.1);
        y += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        z += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        t += h;
        if !y.is_finite() || y.abs() >= 1e6 {
            return None;
        }
        op.accept(t, &[y]).unwrap();
        if t > 50.0 {
            late_max = late_max.max(y.abs());
        }
    }
    Some(late_max)
}

#[test]
fn explicit_rk4_with_stage_values_is_robust_under_heavy_damping() {
    // κ = 3 at ω = 1 (far beyond structural damping levels), steps up to h = 1.
    let alpha = 0.9;
    let fine = rk4_damped_oscillator(alpha, 3.0, 0.05, false).unwrap();
    for h in [0.5, 1.0] {
        let stage = rk4_damped_oscillator(alpha, 3.0, h, false);
        let extrap = rk4_damped_oscillator(alpha, 3.0, h, true);
        println!("heavy damping α={alpha} κ=3 h={h}: late max|q| fine {fine:.4e}, stage values {stage:?}, extrapolated {extrap:?} (None = blew up)");
        let stage = stage.expect("stage-value RK4 must stay bounded");
        assert!((stage - fine).abs() < 0.05 * fine, "{stage} vs {fine}");
    }
}

/// A signal and its exact Caputo derivative (α, t) ↦ D^α x(t).
type SignalWithCaputo = (fn(f64) -> f64, fn(f64, f64) -> f64);

/// (estimate, true max error) over the accepted points of a uniform grid on [0, 1].
fn step_error_indicator_vs_truth(
    alpha: f64,
    n: usize,
    full: bool,
    signal: SignalWithCaputo,
) -> (f64, f64) {
    let (x_of, caputo_of) = signal;
    let grid = uniform(1.0, n);
    let mut op: Box<dyn FractionalOperator> = if full {
        Box::new(FullMemoryCaputo::new(alpha, 1).unwrap())
    } else {
        Box::new(soe(alpha, 1, min_step(&grid), 1.0, 1e-12))
    };
    op.reset(0.0, &[x_of(0.0)]).unwrap();
    let mut monitor = StepErrorMonitor::new(op.as_ref(), 0.0);
    let mut truth: f64 = 0.0;
    let mut out = [0.0];
    for &t in &grid[1..] {
        let x = [x_of(t)];
        monitor.observe(op.as_ref(), t, &x).unwrap();
        op.evaluate(t, &x, &mut out).unwrap();
        truth = truth.max((out[0] - caputo_of(alpha, t)).abs());
        op.accept(t, &x).unwrap();
    }
    (monitor.absolute(), truth)
}

fn cubic(t: f64) -> f64 {
    t * t * t
}

fn cubic_caputo(alpha: f64, t: f64) -> f64 {
    6.0 / libm::tgamma(4.0 - alpha) * t.powf(3.0 - alpha)
}

#[test]
fn step_error_indicator_bounds_the_true_error_and_has_its_order() {
    let signals: [(&str, SignalWithCaputo); 2] = [
        ("t³", (cubic, cubic_caputo)),
        ("quintic", (smooth_signal, smooth_signal_caputo)),
    ];
    for (name, signal) in signals {
        for alpha in [0.3, 0.5, 0.8] {
            let mut prev: Option<(f64, f64)> = None;
            for n in [40, 80, 160, 320] {
                let (ind, truth) = step_error_indicator_vs_truth(alpha, n, false, signal);
                let (ind_full, _) = step_error_indicator_vs_truth(alpha, n, true, signal);
                let ratio = ind / truth;
                let orders = prev.map(|(pi, pt)| (order(pi, ind), order(pt, truth)));
                println!(
                "{name}, α = {alpha}, N = {n}: estimate {ind:.3e}, true error {truth:.3e}, ratio {ratio:.2}, orders (estimate, true) {orders:.2?}"
            );
                assert!(
                    (ind - ind_full).abs() <= 1e-9 * ind,
                    "SOE and full memory agree"
                );
                assert!(
                    (0.9..3.0).contains(&ratio),
                    "an estimate within a small factor, from above"
                );
                if let Some((oi, _)) = orders {
                    assert!((oi - (3.0 - alpha)).abs() < 0.25, "estimate order {oi}");
                }
                prev = Some((ind, truth));
            }
        }
    }
}
