//! What the right-hand side costs as effects are turned off, N = 4 modes per field: one
//! evaluation of M(q) and f (at full dimension, the removed coordinates held at 0, as the
//! runtime does), then the L D Lᵀ solve of the unknowns' block M_ff a = f_f (the
//! coordinates an effect carries drop out of it), into preallocated storage. Effects are
//! turned off cumulatively, from all on to the linear planar beam; the operation counts
//! the generated code reports (`Model::force_operations`, `mass_operations`) are printed
//! beside. `cargo bench -p workspace-tests --bench effects_rhs`.
//!
//! The solve is the same hand-written L D Lᵀ as in `rhs.rs` (copied: benches are separate
//! crates), at the unknowns' count.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use model_runtime::model::{Basis, Model};
use std::hint::black_box;
use workspace_tests::models::Arm4;

const D: usize = Arm4::DIM;

/// The cumulative steps: a label and the effects it turns off on top of the previous.
const STEPS: &[(&str, &[&str])] = &[
    ("all on", &[]),
    ("- payload_inertia", &["payload_inertia"]),
    ("- vw_coupling", &["vw_coupling"]),
    ("- coriolis", &["coriolis"]),
    (
        "planar: - vertical - hub_translation",
        &["vertical", "hub_translation"],
    ),
    (
        "- internal_damping - base_damping - gravity",
        &["internal_damping", "base_damping", "gravity"],
    ),
    (
        "linear: - centrifugal - stiffening",
        &["centrifugal", "stiffening"],
    ),
];

use workspace_tests::Rng;

/// Solves `A x = b` for the leading `n x n` block in place (A = L D Lᵀ, lower triangle
/// read); false if a pivot is not positive.
fn ldlt_solve(a: &mut [[f64; D]; D], b: &mut [f64; D], n: usize) -> bool {
    let mut dinv = [0.0; D];
    let mut col = [0.0; D];
    for j in 0..n {
        let d = a[j][j];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let r = 1.0 / d;
        dinv[j] = r;
        for i in j + 1..n {
            col[i] = a[i][j];
            a[i][j] *= r;
        }
        for i in j + 1..n {
            let (head, tail) = a[i].split_at_mut(j + 1);
            let lij = head[j];
            for (x, c) in tail[..i - j].iter_mut().zip(&col[j + 1..=i]) {
                *x -= lij * c;
            }
        }
    }
    for k in 0..n {
        let x = b[k];
        for i in k + 1..n {
            b[i] -= a[i][k] * x;
        }
    }
    for i in 0..n {
        b[i] *= dinv[i];
    }
    for i in (0..n).rev() {
        let x = b[i];
        for (bk, l) in b[..i].iter_mut().zip(&a[i][..i]) {
            *bk -= l * x;
        }
    }
    true
}

struct Case {
    label: &'static str,
    mask: u64,
    /// State indices of the unknowns.
    free: Vec<usize>,
    q: [f64; D],
    u: [f64; D],
}

fn cases(model: &dyn Model) -> Vec<Case> {
    let desc = model.description();
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    // As in rhs.rs: modal amplitudes decaying like 1/k^2 from 2 cm, rates likewise.
    let mut scale = [1.0; D];
    for c in &desc.coordinates {
        if c.is_field {
            for k in 0..c.count {
                scale[c.offset + k] = 0.02 / ((k + 1) * (k + 1)) as f64;
            }
        }
    }
    let q0: [f64; D] = std::array::from_fn(|i| scale[i] * rng.uniform());
    let u0: [f64; D] = std::array::from_fn(|i| 10.0 * scale[i] * rng.uniform());
    let mut mask = desc.all_effects();
    let mut out = Vec::new();
    for (label, off) in STEPS {
        for e in *off {
            let k = desc
                .effects
                .iter()
                .position(|x| x.name == *e)
                .unwrap_or_else(|| panic!("no effect {e}"));
            mask &= !(1 << k);
        }
        // Coordinates carried by an effect that is off are removed (held at 0).
        let removed: Vec<&str> = desc
            .effects
            .iter()
            .enumerate()
            .filter(|(k, _)| mask & (1 << k) == 0)
            .flat_map(|(_, e)| e.carries.iter().copied())
            .collect();
        let mut free = Vec::new();
        let (mut q, mut u) = (q0, u0);
        for c in &desc.coordinates {
            for i in c.offset..c.offset + c.count {
                if removed.contains(&c.name) {
                    q[i] = 0.0;
                    u[i] = 0.0;
                } else {
                    free.push(i);
                }
            }
        }
        out.push(Case {
            label,
            mask,
            free,
            q,
            u,
        });
    }
    out
}

/// One right-hand side: M and f at full dimension, then the unknowns' accelerations.
fn rhs(
    model: &dyn Model,
    c: &Case,
    inputs: &[f64],
    m: &mut [[f64; D]; D],
    f: &mut [f64; D],
    mff: &mut [[f64; D]; D],
    a: &mut [f64; D],
) -> bool {
    if model.mass(&c.q, c.mask, m.as_flattened_mut()).is_err()
        || model
            .forces(
                &model_runtime::model::Point {
                    t: 0.0,
                    q: &c.q,
                    u: &c.u,
                    inputs,
                    frac: &c.u,
                    effects: c.mask,
                },
                f,
            )
            .is_err()
    {
        return false;
    }
    for (r, &i) in c.free.iter().enumerate() {
        for (s, &j) in c.free.iter().enumerate() {
            mff[r][s] = m[i][j];
        }
        a[r] = f[i];
    }
    ldlt_solve(mff, a, c.free.len())
}

fn bench(cr: &mut Criterion) {
    let model =
        Arm4::new(&Arm4::description().defaults(), Basis::Eigenfunctions).expect("arm builds");
    let model: &dyn Model = &model;
    let inputs = vec![0.3; model.description().inputs.len()];
    let cases = cases(model);
    let (mut m, mut f, mut mff, mut a) = ([[0.0; D]; D], [0.0; D], [[0.0; D]; D], [0.0; D]);
    println!("| step | effects on | unknowns | force ops | mass ops |");
    for c in &cases {
        assert!(
            rhs(model, c, &inputs, &mut m, &mut f, &mut mff, &mut a),
            "{}: M_ff not positive definite",
            c.label
        );
        let on: Vec<&str> = model
            .description()
            .effects
            .iter()
            .enumerate()
            .filter(|(k, _)| c.mask & (1 << k) != 0)
            .map(|(_, e)| e.name)
            .collect();
        println!(
            "| {} | {} | {} | {} | {} |",
            c.label,
            on.len(),
            c.free.len(),
            model.force_operations(c.mask).total(),
            model.mass_operations(c.mask).total()
        );
    }
    let mut g = cr.benchmark_group("effects_n4");
    for (k, c) in cases.iter().enumerate() {
        g.bench_function(BenchmarkId::new("rhs", format!("{k} {}", c.label)), |b| {
            b.iter(|| {
                rhs(
                    model,
                    black_box(c),
                    &inputs,
                    &mut m,
                    &mut f,
                    &mut mff,
                    &mut a,
                )
            })
        });
        g.bench_function(
            BenchmarkId::new("forces", format!("{k} {}", c.label)),
            |b| {
                b.iter(|| {
                    model.forces(
                        &model_runtime::model::Point {
                            t: 0.0,
                            q: black_box(&c.q),
                            u: black_box(&c.u),
                            inputs: &inputs,
                            frac: &c.u,
                            effects: c.mask,
                        },
                        &mut f,
                    )
                })
            },
        );
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
