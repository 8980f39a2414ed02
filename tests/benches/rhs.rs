//! Cost of the generated arm's right-hand side for N = 1, 2, 4, 6, 8 modes per field: one
//! mass matrix, one force vector, one full right-hand side (mass + forces + Cholesky (L D Lᵀ) solve
//! of M a = f into preallocated fixed-size storage, so the timed loop does not allocate),
//! and the analytic force Jacobians; at a random state with every effect on. The solve is
//! also timed alone: the L D Lᵀ used here, a textbook L Lᵀ, nalgebra's fixed-size
//! `cholesky()`, and the L D Lᵀ applied to M's two coupling blocks separately.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use model_runtime::model::{Basis, Model};
use nalgebra::{SMatrix, SVector};
use std::hint::black_box;
use workspace_tests::models::*;

use workspace_tests::Rng;

/// The arguments of one right-hand-side evaluation.
struct State<const D: usize> {
    q: [f64; D],
    u: [f64; D],
    frac: [f64; D],
    inputs: Vec<f64>,
    effects: u64,
}

fn state<const D: usize>(model: &dyn Model) -> State<D> {
    assert_eq!(model.dim(), D, "bench dimension");
    let mut rng = Rng(0x2545_f491_4f6c_dd1d ^ D as u64);
    // A state the arm visits: hub angle and base offset of order one, modal amplitudes
    // decaying like 1/k^2 from 2 cm (a tip slope well inside the pruned model's small
    // slopes at every N; equal amplitudes on all 8 modes would bend the tip past 1 rad),
    // rates likewise.
    let mut scale = [1.0; D];
    for c in &model.description().coordinates {
        if c.is_field {
            for k in 0..c.count {
                scale[c.offset + k] = 0.02 / ((k + 1) * (k + 1)) as f64;
            }
        }
    }
    let q = std::array::from_fn(|i| scale[i] * rng.uniform());
    let u = std::array::from_fn(|i| 10.0 * scale[i] * rng.uniform());
    // alpha = 1 by default (Kelvin-Voigt): D^alpha q is the velocity.
    let frac = u;
    let inputs = (0..model.description().inputs.len())
        .map(|_| rng.uniform())
        .collect();
    State {
        q,
        u,
        frac,
        inputs,
        effects: model.description().all_effects(),
    }
}

/// Overwrites `b` with the solution of `A x = b` by the square-root-free Cholesky
/// factorization `A = L D Lᵀ`, in place; false if a pivot is not positive (A not SPD).
/// Reads only the lower triangle of the row-major `A`, as the runtime's integrators do:
/// the pruned mass matrix is not exactly symmetric once w is deflected.
///
/// Hand-written so that the factorization works in place on the preallocated row-major
/// buffer the model fills: square-root-free and right-looking, so its inner loops are
/// independent multiply-adds over contiguous row slices. A textbook L Lᵀ and nalgebra's
/// fixed-size `cholesky()` are timed beside it.
fn ldlt_solve<const D: usize>(a: &mut [[f64; D]; D], b: &mut [f64; D]) -> bool {
    let mut dinv = [0.0; D];
    let mut col = [0.0; D];
    for j in 0..D {
        let d = a[j][j];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let r = 1.0 / d;
        dinv[j] = r;
        for i in j + 1..D {
            col[i] = a[i][j];
            a[i][j] *= r;
        }
        for i in j + 1..D {
            let (head, tail) = a[i].split_at_mut(j + 1);
            let lij = head[j];
            for (x, c) in tail[..i - j].iter_mut().zip(&col[j + 1..=i]) {
                *x -= lij * c;
            }
        }
    }
    for k in 0..D {
        let x = b[k];
        for i in k + 1..D {
            b[i] -= a[i][k] * x;
        }
    }
    for i in 0..D {
        b[i] *= dinv[i];
    }
    for i in (0..D).rev() {
        let x = b[i];
        for (bk, l) in b[..i].iter_mut().zip(&a[i][..i]) {
            *bk -= l * x;
        }
    }
    true
}

/// The textbook left-looking `A = L Lᵀ` (dot products, a square root per column), kept to
/// show what the latency-bound form costs.
fn llt_solve<const D: usize>(a: &mut [[f64; D]; D], b: &mut [f64; D]) -> bool {
    let mut inv = [0.0; D];
    for j in 0..D {
        let (above, rest) = a.split_at_mut(j);
        let rj = &mut rest[0];
        for k in 0..j {
            let rk = &above[k];
            let s: f64 = (0..k).map(|p| rj[p] * rk[p]).sum();
            rj[k] = (rj[k] - s) * inv[k];
        }
        let d = rj[j] - (0..j).map(|p| rj[p] * rj[p]).sum::<f64>();
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let l = d.sqrt();
        rj[j] = l;
        inv[j] = 1.0 / l;
    }
    for i in 0..D {
        let s: f64 = (0..i).map(|k| a[i][k] * b[k]).sum();
        b[i] = (b[i] - s) * inv[i];
    }
    for i in (0..D).rev() {
        b[i] *= inv[i];
        let x = b[i];
        for k in 0..i {
            b[k] -= a[i][k] * x;
        }
    }
    true
}

/// nalgebra's fixed-size Cholesky on the same M; `m` holds the row-major M, which nalgebra
/// reads as its transpose, so M's lower triangle is mirrored over the rest first.
fn nalgebra_solve<const D: usize>(m: &mut SMatrix<f64, D, D>, b: &mut SVector<f64, D>) -> bool {
    m.fill_lower_triangle_with_upper_triangle();
    match m.cholesky() {
        Some(ch) => {
            ch.solve_mut(b);
            true
        }
        None => false,
    }
}

/// The coupling blocks of M: the connected sets of coordinates under M's nonzero entries,
/// as text, e.g. `[theta v] [d w]`.
fn blocks<const D: usize>(model: &dyn Model, m: &[[f64; D]; D]) -> String {
    let mut block: [usize; D] = std::array::from_fn(|i| i);
    // Label propagation to a fixed point: D is tiny.
    let mut changed = true;
    while changed {
        changed = false;
        for i in 0..D {
            for j in 0..D {
                if (m[i][j] != 0.0 || m[j][i] != 0.0) && block[j] < block[i] {
                    block[i] = block[j];
                    changed = true;
                }
            }
        }
    }
    let mut roots: Vec<usize> = block.to_vec();
    roots.sort_unstable();
    roots.dedup();
    roots
        .iter()
        .map(|r| {
            let names: Vec<&str> = model
                .description()
                .coordinates
                .iter()
                .filter(|c| (c.offset..c.offset + c.count).all(|i| block[i] == *r))
                .map(|c| c.name)
                .collect();
            format!("[{}]", names.join(" "))
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// M's two coupling blocks, `[theta v]` and `[d w]`, as state indices (B = N + 1).
fn block_indices<const B: usize>(model: &dyn Model) -> [[usize; B]; 2] {
    let desc = model.description();
    let at = |name: &str| {
        desc.coordinate(name)
            .unwrap_or_else(|| panic!("the arm has `{name}`"))
            .offset
    };
    let block = |coord: &str, field: &str| {
        let (c, f) = (at(coord), at(field));
        std::array::from_fn(|k| if k == 0 { c } else { f + k - 1 })
    };
    [block("theta", "v"), block("d", "w")]
}

/// M a = f block by block (M has no entries between the blocks): two (N+1)-sized
/// factorizations instead of one of size 2N+2, about a quarter of the work.
fn block_solve<const D: usize, const B: usize>(
    m: &[[f64; D]; D],
    f: &mut [f64; D],
    blocks: &[[usize; B]; 2],
) -> bool {
    for idx in blocks {
        let mut a: [[f64; B]; B] =
            std::array::from_fn(|i| std::array::from_fn(|j| m[idx[i]][idx[j]]));
        let mut b: [f64; B] = std::array::from_fn(|i| f[idx[i]]);
        if !ldlt_solve(&mut a, &mut b) {
            return false;
        }
        for (i, x) in idx.iter().zip(b) {
            f[*i] = x;
        }
    }
    true
}

/// Accelerations: M(q) a = f(t, q, u, ...).
fn rhs<const D: usize>(
    model: &dyn Model,
    s: &State<D>,
    m: &mut [[f64; D]; D],
    a: &mut [f64; D],
) -> bool {
    model.mass(&s.q, s.effects, m.as_flattened_mut()).is_ok()
        && model
            .forces(
                &model_runtime::model::Point {
                    t: 0.0,
                    q: &s.q,
                    u: &s.u,
                    inputs: &s.inputs,
                    frac: &s.frac,
                    effects: s.effects,
                },
                a,
            )
            .is_ok()
        && ldlt_solve(m, a)
}

fn bench_model<const D: usize, const B: usize>(c: &mut Criterion, n: usize, model: &dyn Model) {
    let s = state::<D>(model);
    let mut m0 = [[0.0; D]; D];
    let mut f0 = [0.0; D];
    model
        .mass(&s.q, s.effects, m0.as_flattened_mut())
        .expect("mass");
    model
        .forces(
            &model_runtime::model::Point {
                t: 0.0,
                q: &s.q,
                u: &s.u,
                inputs: &s.inputs,
                frac: &s.frac,
                effects: s.effects,
            },
            &mut f0,
        )
        .expect("forces");
    let sm = SMatrix::<f64, D, D>::from_row_slice(m0.as_flattened());
    let asym = (sm - sm.transpose()).abs().max() / sm.abs().max();
    // The solves agree (a check that the hand-written ones are right).
    let (mut m, mut a) = (m0, f0);
    assert!(
        ldlt_solve(&mut m, &mut a),
        "N = {n}: M not positive definite"
    );
    let (mut m2, mut a2) = (m0, f0);
    assert!(llt_solve(&mut m2, &mut a2));
    let (mut nm, mut nb) = (
        SMatrix::<f64, D, D>::from_column_slice(m0.as_flattened()),
        SVector::<f64, D>::from(f0),
    );
    assert!(nalgebra_solve(&mut nm, &mut nb));
    let diff = (SVector::<f64, D>::from(a) - nb).abs().max() / nb.abs().max();
    let diff2 = (SVector::<f64, D>::from(a2) - nb).abs().max() / nb.abs().max();
    assert!(
        diff.max(diff2) < 1e-12,
        "N = {n}: solves differ by {diff:e}, {diff2:e}"
    );
    let split = blocks(model, &m0);
    assert_eq!(split, "[theta v] [d w]", "N = {n}: M's blocks");
    let bidx = block_indices::<B>(model);
    let mut a3 = f0;
    assert!(block_solve(&m0, &mut a3, &bidx));
    let diff3 = (SVector::<f64, D>::from(a3) - nb).abs().max() / nb.abs().max();
    assert!(diff3 < 1e-12, "N = {n}: block solve differs by {diff3:e}");
    println!(
        "N = {n}: dim {D}, |M - M^T|max / |M|max = {asym:.1e}, M's blocks {} at the bench state",
        split
    );

    let mut jq = vec![0.0; D * D];
    let mut ju = vec![0.0; D * D];
    let mut jf = vec![0.0; D * D];
    let mut f = [0.0; D];

    let mut g = c.benchmark_group("arm");
    g.bench_function(BenchmarkId::new("mass", n), |b| {
        b.iter(|| model.mass(black_box(&s.q), s.effects, m.as_flattened_mut()))
    });
    g.bench_function(BenchmarkId::new("forces", n), |b| {
        b.iter(|| {
            model.forces(
                &model_runtime::model::Point {
                    t: 0.0,
                    q: black_box(&s.q),
                    u: black_box(&s.u),
                    inputs: &s.inputs,
                    frac: &s.frac,
                    effects: s.effects,
                },
                &mut f,
            )
        })
    });
    g.bench_function(BenchmarkId::new("solve", n), |b| {
        b.iter(|| {
            m = black_box(m0);
            f = black_box(f0);
            ldlt_solve(&mut m, &mut f)
        })
    });
    g.bench_function(BenchmarkId::new("solve llt", n), |b| {
        b.iter(|| {
            m = black_box(m0);
            f = black_box(f0);
            llt_solve(&mut m, &mut f)
        })
    });
    g.bench_function(BenchmarkId::new("solve blocks", n), |b| {
        b.iter(|| {
            f = black_box(f0);
            block_solve(black_box(&m0), &mut f, &bidx)
        })
    });
    g.bench_function(BenchmarkId::new("solve nalgebra", n), |b| {
        b.iter(|| {
            nm.as_mut_slice()
                .copy_from_slice(black_box(m0.as_flattened()));
            nb.as_mut_slice().copy_from_slice(black_box(&f0));
            nalgebra_solve(&mut nm, &mut nb)
        })
    });
    g.bench_function(BenchmarkId::new("rhs", n), |b| {
        b.iter(|| rhs(model, black_box(&s), &mut m, &mut f))
    });
    g.bench_function(BenchmarkId::new("jacobian", n), |b| {
        b.iter(|| {
            model.force_jacobians(
                &model_runtime::model::Point {
                    t: 0.0,
                    q: black_box(&s.q),
                    u: black_box(&s.u),
                    inputs: &s.inputs,
                    frac: &s.frac,
                    effects: s.effects,
                },
                model_runtime::model::Jacobians {
                    dfdq: &mut jq,
                    dfdu: &mut ju,
                    dfdfrac: &mut jf,
                },
            )
        })
    });
    g.finish();
}

macro_rules! arm {
    ($ty:ty) => {
        <$ty>::new(&<$ty>::description().defaults(), Basis::Eigenfunctions).expect("arm builds")
    };
}

fn bench(c: &mut Criterion) {
    bench_model::<{ Arm1::DIM }, { 1 + 1 }>(c, 1, &arm!(Arm1));
    bench_model::<{ Arm2::DIM }, { 2 + 1 }>(c, 2, &arm!(Arm2));
    bench_model::<{ Arm4::DIM }, { 4 + 1 }>(c, 4, &arm!(Arm4));
    bench_model::<{ Arm6::DIM }, { 6 + 1 }>(c, 6, &arm!(Arm6));
    bench_model::<{ Arm8::DIM }, { 8 + 1 }>(c, 8, &arm!(Arm8));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50);
    targets = bench
}
criterion_main!(benches);
