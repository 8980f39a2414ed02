//! The torsion arm (specs/flexible_arm_torsion.kane, compiled `flexible_arm_torsion` at 4
//! modes per field) with its internal damping E -> E(1 + κD^α) kept: the bending moments
//! of the twisted section damp its curvature, so the forces carry D^α of the 208 products
//! of coordinates the model publishes (`Model::frac_products`) beside D^α of its 12 modal
//! coordinates. θ and d held, gravity off, as scenes/torsion_damped.toml; α = 0.5.
//!
//! Truths, computed here with nothing of the runtime's fractional operator or driver:
//! - the linear modal damping law M q'' + K q + κ K_E D^α q = 0, with M and K the
//!   undamped linearization at rest and K_E its part proportional to E (K at 2E minus K at
//!   E: the torque GJφ' is not damped), solved by a Grünwald–Letnikov (GL) time stepper;
//! - the nonlinear model itself (its generated mass and forces) solved by the same GL
//!   stepper, with D^α of every coordinate and of every product s_k(q) = Π q_i taken by
//!   the GL sum along the stepper's own history, Richardson-extrapolated over two grids;
//! - the energy: E(0) − E(t) of that solution against the work of its damping forces.
//!
//! What is under D^α (which products, with which tables) is the generated code's: these
//! tests check the runtime's histories, the driver and the composed Jacobians against it,
//! not the engine's choice of strain (docs/fractional-damping.md says what that is).

use model_runtime::driver::{self, RunOptions, RunStatus};
use model_runtime::linearize::{linearize, FractionalArgument, LinearizeOptions, OperatingPoint};
use model_runtime::model::{Basis, Model, Point};
use models::FlexibleArmTorsion4 as Torsion4;
use nalgebra::{DMatrix, DVector};
use workspace_tests::histories::Csv;

const KAPPA: f64 = 0.01;
const ALPHA: f64 = 0.5;
const DURATION: f64 = 0.005;
const EVERY: f64 = 1e-4;

/// The initial modal amplitudes at scale `a`: v, w and φ each in their first three modes.
fn initial(a: f64) -> [(&'static str, [f64; 4]); 3] {
    [
        ("v", [a, -0.3 * a, 0.1 * a, 0.0]),
        ("w", [a, 0.3 * a, -0.1 * a, 0.0]),
        ("phi", [0.5 * a, 0.1 * a, 0.0, 0.0]),
    ]
}

fn bit(m: &dyn Model, name: &str) -> u64 {
    let k = m
        .description()
        .effects
        .iter()
        .position(|e| e.name == name)
        .unwrap_or_else(|| panic!("the model has an effect `{name}`"));
    1 << k
}

fn params(edit: &[(&str, f64)]) -> Vec<f64> {
    let desc = Torsion4::description();
    let mut p = desc.defaults();
    for (name, value) in edit {
        p[desc.parameter_index(name).expect(name)] = *value;
    }
    p
}

/// The arm with θ and d held: its free coordinates (full-state indices) and the full
/// state of the initial modal amplitudes.
struct Arm {
    model: Torsion4,
    n: usize,
    free: Vec<usize>,
    products: Vec<Vec<usize>>,
    effects: u64,
    damping: u64,
}

impl Arm {
    fn new(p: &[f64]) -> Self {
        let model = Torsion4::new(p, Basis::Eigenfunctions).expect("builds");
        let desc = model.description().clone();
        let n = model.dim();
        let held: Vec<usize> = ["theta", "d"]
            .iter()
            .map(|c| desc.coordinate(c).expect(c).offset)
            .collect();
        let free = (0..n).filter(|i| !held.contains(i)).collect();
        let products = model.frac_products();
        let effects = desc.all_effects() & !bit(&model, "gravity");
        let damping = bit(&model, "internal_damping");
        Arm {
            model,
            n,
            free,
            products,
            effects,
            damping,
        }
    }

    fn full(&self, xf: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; self.n];
        for (k, &i) in self.free.iter().enumerate() {
            x[i] = xf[k];
        }
        x
    }

    fn q0(&self, a: f64) -> Vec<f64> {
        let desc = self.model.description();
        let mut q = vec![0.0; self.n];
        for (field, amps) in initial(a) {
            let c = desc.coordinate(field).expect(field);
            assert_eq!(c.count, amps.len());
            q[c.offset..c.offset + c.count].copy_from_slice(&amps);
        }
        self.free.iter().map(|&i| q[i]).collect()
    }

    /// The GL stepper's signals at the free q: the coordinates, then each product
    /// s_k = Π q_i (written here from the published index lists).
    fn signals(&self, qf: &[f64]) -> Vec<f64> {
        let q = self.full(qf);
        let mut x = qf.to_vec();
        x.extend(
            self.products
                .iter()
                .map(|p| p.iter().map(|&i| q[i]).product::<f64>()),
        );
        x
    }

    /// The model's `frac` (full state, then products) from D^α of the signals.
    fn frac(&self, d: &[f64]) -> Vec<f64> {
        let nf = self.free.len();
        let mut frac = self.full(&d[..nf]);
        frac.extend_from_slice(&d[nf..]);
        frac
    }

    /// Free generalized forces at (q, u, D^α signals) with `effects`.
    fn forces(&self, qf: &[f64], uf: &[f64], d: &[f64], effects: u64) -> Vec<f64> {
        let (q, u, frac) = (self.full(qf), self.full(uf), self.frac(d));
        let mut f = vec![0.0; self.n];
        self.model
            .forces(
                &Point {
                    t: 0.0,
                    q: &q,
                    u: &u,
                    inputs: &[0.0, 0.0],
                    frac: &frac,
                    effects,
                },
                &mut f,
            )
            .expect("forces");
        self.free.iter().map(|&i| f[i]).collect()
    }

    fn mass(&self, qf: &[f64]) -> DMatrix<f64> {
        let q = self.full(qf);
        let mut m = vec![0.0; self.n * self.n];
        self.model.mass(&q, self.effects, &mut m).expect("mass");
        let nf = self.free.len();
        DMatrix::from_fn(nf, nf, |r, c| m[self.free[r] * self.n + self.free[c]])
    }

    fn accel(&self, qf: &[f64], uf: &[f64], d: &[f64]) -> Vec<f64> {
        let f = DVector::from_vec(self.forces(qf, uf, d, self.effects));
        let a = self.mass(qf).lu().solve(&f).expect("mass not singular");
        a.as_slice().to_vec()
    }

    /// Power of the internal damping: (f − f without it)·u.
    fn damping_power(&self, qf: &[f64], uf: &[f64], d: &[f64]) -> f64 {
        let on = self.forces(qf, uf, d, self.effects);
        let off = self.forces(qf, uf, d, self.effects & !self.damping);
        on.iter()
            .zip(&off)
            .zip(uf)
            .map(|((a, b), u)| (a - b) * u)
            .sum()
    }

    fn energy(&self, qf: &[f64], uf: &[f64]) -> f64 {
        let u = DVector::from_column_slice(uf);
        let kinetic = 0.5 * (u.transpose() * self.mass(qf) * &u)[(0, 0)];
        let v = self
            .model
            .potential_energy(&self.full(qf), self.effects)
            .expect("potential");
        kinetic + v
    }
}

/// A history sampled every EVERY: free coordinates, and (nonlinear runs) the work the
/// damping did and the energy.
struct History {
    q: Vec<Vec<f64>>,
    dissipated: Vec<f64>,
    energy: Vec<f64>,
}

/// The stepper's model: signals, accelerations, damping power and energy.
trait Dynamics {
    fn signals(&self, q: &[f64]) -> Vec<f64>;
    fn accel(&self, q: &[f64], u: &[f64], d: &[f64]) -> Vec<f64>;
    fn power(&self, _q: &[f64], _u: &[f64], _d: &[f64]) -> f64 {
        0.0
    }
    fn energy(&self, _q: &[f64], _u: &[f64]) -> f64 {
        0.0
    }
}

/// Velocity Verlet on a grid of step h, with Heun's correction for the forces that depend
/// on u; D^α of each signal by the GL sum of the signal minus its initial value (Caputo,
/// at rest before 0): first order in h. Started from rest at q0.
fn grunwald_letnikov(sys: &dyn Dynamics, q0: &[f64], h: f64) -> History {
    let steps = (DURATION / h).round() as usize;
    let stride = (EVERY / h).round() as usize;
    assert!(
        ((steps as f64) * h - DURATION).abs() < 1e-12 && (stride as f64 * h - EVERY).abs() < 1e-15
    );
    let mut g = vec![1.0; steps + 1];
    for j in 1..=steps {
        g[j] = g[j - 1] * (1.0 - (ALPHA + 1.0) / j as f64);
    }
    let scale = h.powf(-ALPHA);
    let x0 = sys.signals(q0);
    let ns = x0.len();
    let mut x: Vec<Vec<f64>> = vec![vec![0.0; ns]];
    let gl = |x: &[Vec<f64>]| -> Vec<f64> {
        let m = x.len() - 1;
        let mut d = vec![0.0; ns];
        for (j, gj) in g.iter().enumerate().take(m + 1) {
            for (o, v) in d.iter_mut().zip(&x[m - j]) {
                *o += gj * v;
            }
        }
        d.iter_mut().for_each(|o| *o *= scale);
        d
    };
    let (mut q, mut u) = (q0.to_vec(), vec![0.0; q0.len()]);
    let mut d = vec![0.0; ns];
    let mut a = sys.accel(&q, &u, &d);
    let mut p = sys.power(&q, &u, &d);
    let mut work = 0.0;
    let mut out = History {
        q: vec![q.clone()],
        dissipated: vec![0.0],
        energy: vec![sys.energy(&q, &u)],
    };
    for m in 1..=steps {
        for i in 0..q.len() {
            q[i] += h * u[i] + 0.5 * h * h * a[i];
        }
        x.push(
            sys.signals(&q)
                .iter()
                .zip(&x0)
                .map(|(s, s0)| s - s0)
                .collect(),
        );
        d = gl(&x);
        let predicted: Vec<f64> = u.iter().zip(&a).map(|(u, a)| u + h * a).collect();
        let a_pred = sys.accel(&q, &predicted, &d);
        for i in 0..u.len() {
            u[i] += 0.5 * h * (a[i] + a_pred[i]);
        }
        a = sys.accel(&q, &u, &d);
        let p_new = sys.power(&q, &u, &d);
        work -= 0.5 * h * (p + p_new);
        p = p_new;
        if m % stride == 0 {
            out.q.push(q.clone());
            out.dissipated.push(work);
            out.energy.push(sys.energy(&q, &u));
        }
    }
    out
}

/// (r·fine − coarse)/(r − 1): cancels the error term in h^p of a halved step, r = 2^p.
fn richardson(coarse: &History, fine: &History, r: f64) -> History {
    let ex = |c: &[f64], f: &[f64]| -> Vec<f64> {
        c.iter()
            .zip(f)
            .map(|(c, f)| (r * f - c) / (r - 1.0))
            .collect()
    };
    History {
        q: coarse
            .q
            .iter()
            .zip(&fine.q)
            .map(|(c, f)| ex(c, f))
            .collect(),
        dissipated: ex(&coarse.dissipated, &fine.dissipated),
        energy: ex(&coarse.energy, &fine.energy),
    }
}

impl Dynamics for Arm {
    fn signals(&self, q: &[f64]) -> Vec<f64> {
        Arm::signals(self, q)
    }
    fn accel(&self, q: &[f64], u: &[f64], d: &[f64]) -> Vec<f64> {
        Arm::accel(self, q, u, d)
    }
    fn power(&self, q: &[f64], u: &[f64], d: &[f64]) -> f64 {
        self.damping_power(q, u, d)
    }
    fn energy(&self, q: &[f64], u: &[f64]) -> f64 {
        Arm::energy(self, q, u)
    }
}

/// The nonlinear model with the products' D^α zeroed: what a law without their histories
/// would do (the sensitivity check).
struct WithoutProducts<'a>(&'a Arm);

impl Dynamics for WithoutProducts<'_> {
    fn signals(&self, q: &[f64]) -> Vec<f64> {
        q.to_vec()
    }
    fn accel(&self, q: &[f64], u: &[f64], d: &[f64]) -> Vec<f64> {
        let mut full = d.to_vec();
        full.resize(q.len() + self.0.products.len(), 0.0);
        self.0.accel(q, u, &full)
    }
}

/// M q'' + K q + κ K_E D^α q = 0 in the free coordinates.
struct LinearLaw {
    minv_k: DMatrix<f64>,
    minv_ke: DMatrix<f64>,
}

impl Dynamics for LinearLaw {
    fn signals(&self, q: &[f64]) -> Vec<f64> {
        q.to_vec()
    }
    fn accel(&self, q: &[f64], _u: &[f64], d: &[f64]) -> Vec<f64> {
        let a = -(&self.minv_k * DVector::from_column_slice(q))
            - KAPPA * (&self.minv_ke * DVector::from_column_slice(d));
        a.as_slice().to_vec()
    }
}

/// The runtime's run of the arm from modal amplitudes at scale `a`: the free coordinates
/// at every sample (the CSV's modal columns, in state order), the damping's work column
/// and the summary's energy balance error.
fn run(arm: &Arm, a: f64, solver: &str, dir: &std::path::Path) -> (History, f64, f64) {
    model_runtime::registry::install(models::MODELS);
    let init: Vec<String> = initial(a)
        .iter()
        .map(|(f, v)| format!("{f} = {v:?}"))
        .collect();
    let text = format!(
        "model = \"flexible_arm_torsion\"\nmodes = {{ v = 4, w = 4, phi = 4 }}\n\
         duration = {DURATION}\neffects_off = [\"gravity\"]\n\
         [parameters]\nkappa = {KAPPA}\nalpha = {ALPHA}\n\
         [initial]\n{}\n[prescribed]\ntheta = \"fixed\"\nd = \"fixed\"\n\
         [damping]\nmethod = \"soe\"\ntol = 1e-10\n[solver]\n{solver}\n\
         [output]\ndir = \"{}\"\nevery = {EVERY}\nplots = false\n",
        init.join("\n"),
        dir.display()
    );
    let s = driver::parse(&text, "frac_products.toml").unwrap_or_else(|e| panic!("{}", e.render()));
    let r = driver::run_scene(&s, &RunOptions::default()).expect("runs");
    assert_eq!(r.summary.status, RunStatus::Completed);
    let csv = Csv::read(&r.dir.join("timeseries.csv"));
    let names: Vec<String> = arm
        .model
        .description()
        .coordinates
        .iter()
        .flat_map(|c| (1..=c.count).map(move |k| (c.offset + k - 1, format!("{}{k}", c.name))))
        .filter(|(i, _)| arm.free.contains(i))
        .map(|(_, name)| name)
        .collect();
    assert_eq!(names.len(), arm.free.len());
    let columns: Vec<Vec<f64>> = names.iter().map(|c| csv.column(c)).collect();
    let samples = columns[0].len();
    let q = (0..samples)
        .map(|k| columns.iter().map(|c| c[k]).collect())
        .collect();
    let work = csv.column("dissipated_internal_damping");
    (
        History {
            q,
            dissipated: work,
            energy: csv.column("energy"),
        },
        r.summary.energy_balance_error,
        r.summary.energy_initial_j,
    )
}

/// max over samples and coordinates of |a − b|, relative to the largest |b| of the same
/// field (so that small higher modes count at their field's scale).
fn distance(arm: &Arm, a: &History, b: &History) -> f64 {
    assert_eq!(a.q.len(), b.q.len(), "sample counts");
    let desc = arm.model.description();
    let field_of = |i: usize| {
        desc.coordinates
            .iter()
            .position(|c| (c.offset..c.offset + c.count).contains(&i))
            .expect("a coordinate")
    };
    let fields: Vec<usize> = arm.free.iter().map(|&i| field_of(i)).collect();
    let mut scale = vec![0.0_f64; desc.coordinates.len()];
    for row in &b.q {
        for (k, x) in row.iter().enumerate() {
            scale[fields[k]] = scale[fields[k]].max(x.abs());
        }
    }
    a.q.iter()
        .zip(&b.q)
        .flat_map(|(ra, rb)| {
            ra.iter()
                .zip(rb)
                .enumerate()
                .map(|(k, (x, y))| (x - y).abs() / scale[fields[k]])
                .collect::<Vec<_>>()
        })
        .fold(0.0, f64::max)
}

fn held(arm: &Arm) -> Vec<usize> {
    (0..arm.n).filter(|i| !arm.free.contains(i)).collect()
}

/// The GL solution at scale `a` on two grids (h = 5 and 2.5 µs) and its Richardson
/// extrapolation for an h² leading error: the runs below approach the grids by 4.0× per
/// halving of h (measured 9.96e-4, 2.48e-4, 6.17e-5 at 5, 2.5, 1.25 µs), so the GL sum's
/// first-order term is not what leads here.
fn reference(arm: &Arm, sys: &dyn Dynamics, a: f64) -> (History, Vec<History>) {
    let q0 = arm.q0(a);
    let grids: Vec<History> = [5e-6, 2.5e-6]
        .iter()
        .map(|h| grunwald_letnikov(sys, &q0, *h))
        .collect();
    (richardson(&grids[0], &grids[1], 4.0), grids)
}

/// Small amplitudes: the run with every product's history is the linear modal damping
/// law, computed from the undamped linearization alone. Measured at a = 1e-5: the runs'
/// odd part 6.6e-6 from the law (asserted 3e-5), the run itself 3.4e-4 (its even part:
/// second order in a, 34·a); α = 1: the model's damping matrix is κ K_E to 7e-20.
#[test]
fn small_amplitudes_follow_the_linear_modal_damping_law() {
    let p = params(&[("kappa", KAPPA), ("alpha", ALPHA)]);
    let arm = Arm::new(&p);
    let held = held(&arm);
    let off = ["gravity", "internal_damping"];
    let lin = workspace_tests::linearize_at_rest(&arm.model, &off, held.clone());
    assert_eq!(lin.free, arm.free);
    let e = p[Torsion4::description().parameter_index("E").expect("E")];
    let stiffer = Torsion4::new(
        &params(&[("kappa", KAPPA), ("alpha", ALPHA), ("E", 2.0 * e)]),
        Basis::Eigenfunctions,
    )
    .expect("builds");
    let ke =
        workspace_tests::linearize_at_rest(&stiffer, &off, held.clone()).stiffness - &lin.stiffness;
    // At α = 1 the model's own damping matrix at rest is the law's κ K_E.
    let kv = Torsion4::new(
        &params(&[("kappa", KAPPA), ("alpha", 1.0)]),
        Basis::Eigenfunctions,
    )
    .expect("builds");
    let op = OperatingPoint {
        t: 0.0,
        q: vec![0.0; arm.n],
        u: vec![0.0; arm.n],
        inputs: vec![0.0; 2],
        effects: arm.effects,
    };
    let opts = LinearizeOptions {
        prescribed: held,
        fractional: FractionalArgument::Velocity,
        ..Default::default()
    };
    let c = linearize(&kv, &op, &opts).expect("linearizes").damping;
    let c_err = (&c - KAPPA * &ke).amax() / (KAPPA * ke.amax());
    println!("alpha = 1: |C - kappa K_E| / |kappa K_E| = {c_err:.1e}");
    assert!(c_err < 1e-9, "{c_err:e}");
    let minv = lin.mass.clone().try_inverse().expect("M invertible");
    let law = LinearLaw {
        minv_k: &minv * &lin.stiffness,
        minv_ke: &minv * &ke,
    };
    let (law, grids) = reference(&arm, &law, 1.0);
    let change = distance(&arm, &grids[0], &grids[1]);
    // The runs at ±a: their odd part (q(a) − q(−a))/(2a) is the response of first order
    // in the amplitude (its error O(a²)), their even part the quadratic one.
    let a = 1e-5;
    let tmp = tempfile::tempdir().expect("tempdir");
    let solver = "method = \"dopri5\"\nrtol = 1e-8\natol = 1e-18";
    let (plus, b1, _) = run(&arm, a, solver, &tmp.path().join("plus"));
    let (minus, b2, _) = run(&arm, -a, solver, &tmp.path().join("minus"));
    let part = |sign: f64| History {
        q: plus
            .q
            .iter()
            .zip(&minus.q)
            .map(|(p, m)| {
                p.iter()
                    .zip(m)
                    .map(|(p, m)| (p + sign * m) / (2.0 * a))
                    .collect()
            })
            .collect(),
        dissipated: vec![],
        energy: vec![],
    };
    let scaled = History {
        q: law
            .q
            .iter()
            .map(|r| r.iter().map(|x| a * x).collect())
            .collect(),
        dissipated: vec![],
        energy: vec![],
    };
    let odd = distance(&arm, &part(-1.0), &law);
    // max |even part| at the law's scale: distance(even + law, law).
    let even_plus_law = History {
        q: part(1.0)
            .q
            .iter()
            .zip(&law.q)
            .map(|(e, l)| e.iter().zip(l).map(|(e, l)| e + l).collect())
            .collect(),
        dissipated: vec![],
        energy: vec![],
    };
    let even = distance(&arm, &even_plus_law, &law);
    let raw = distance(&arm, &plus, &scaled);
    println!("a = {a:e}: odd part vs the linear law {odd:.2e} (GL grids differ by {change:.1e}); even part {even:.2e} of the law's scale; the run itself {raw:.2e}; energy balances {b1:.1e}, {b2:.1e}");
    assert!(
        odd < 3e-5,
        "first-order response vs the linear law: {odd:e}"
    );
    // What is left of the run is of second order in the amplitude, and resolved.
    assert!(
        raw < 100.0 * a && raw > 10.0 * odd,
        "the run vs the law: {raw:e}"
    );
    assert!(
        (even - raw).abs() < 0.1 * raw,
        "even part {even:e}, run {raw:e}"
    );
    for b in [b1, b2] {
        assert!(b < 1e-9, "energy balance {b:e}");
    }
}

/// At the scene's amplitude the products matter; the run follows the GL solution of the
/// nonlinear model, explicit and implicit, and its energy balance closes with the
/// damping's work. Measured (a = 1e-2, 5 ms): DOPRI5 and ESDIRK 1.4e-5 from the GL
/// solution (asserted 5e-5), which without the products' histories moves by 1.0e-1; the
/// damping's work (0.33 of E0) within 5.4e-7 of E0 of the GL solution's, whose own
/// balance closes to 3e-9 of E0; the runs' energy balance errors 5.6e-10.
#[test]
fn the_product_histories_follow_the_grunwald_letnikov_solution() {
    let p = params(&[("kappa", KAPPA), ("alpha", ALPHA)]);
    let arm = Arm::new(&p);
    let a = 1e-2;
    // The products by the fields of their factors (what the damping law's strains need).
    let desc = arm.model.description();
    let mut kinds = std::collections::BTreeMap::new();
    for p in &arm.products {
        let names: Vec<&str> = p
            .iter()
            .map(|&i| {
                desc.coordinates
                    .iter()
                    .find(|c| (c.offset..c.offset + c.count).contains(&i))
                    .expect("a coordinate")
                    .name
            })
            .collect();
        *kinds.entry(names.join("*")).or_insert(0) += 1;
    }
    println!("{} products: {kinds:?}", arm.products.len());
    let t0 = std::time::Instant::now();
    let (truth, grids) = reference(&arm, &arm, a);
    let change = distance(&arm, &grids[0], &grids[1]);
    println!("reference {:.1} s", t0.elapsed().as_secs_f64());
    let without = grunwald_letnikov(&WithoutProducts(&arm), &arm.q0(a), 5e-6);
    let sensitivity = distance(&arm, &without, &truth);
    let e0 = truth.energy[0];
    let closes = truth
        .energy
        .iter()
        .zip(&truth.dissipated)
        .map(|(e, w)| (e0 - e - w).abs())
        .fold(0.0, f64::max)
        / e0;
    println!(
        "GL grids differ by {change:.1e}; without the products' histories {sensitivity:.2e}; reference energy balance {closes:.1e} of E0, dissipated {:.3e} of E0",
        truth.dissipated.last().expect("samples") / e0
    );
    let tmp = tempfile::tempdir().expect("tempdir");
    for (name, solver) in [
        ("dopri5", "method = \"dopri5\"\nrtol = 1e-8\natol = 1e-14"),
        ("esdirk", "method = \"esdirk\"\nrtol = 1e-7\natol = 1e-13"),
    ] {
        let t0 = std::time::Instant::now();
        let (got, balance, e0_run) = run(&arm, a, solver, &tmp.path().join(name));
        let d = distance(&arm, &got, &truth);
        let levels: Vec<String> = grids
            .iter()
            .map(|g| format!("{:.2e}", distance(&arm, &got, g)))
            .collect();
        println!("{name}: vs the two grids {levels:?}");
        let gap = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
                / e0
        };
        // The damping's work converges at first order in h (the GL sum's term): its
        // reference is the h-extrapolation of the two grids.
        let work_ref = richardson(&grids[0], &grids[1], 2.0).dissipated;
        let work = gap(&got.dissipated, &work_ref);
        println!(
            "{name}: damping's work vs the grids {:.1e}, {:.1e}, vs their h-extrapolation {work:.1e} of E0",
            gap(&got.dissipated, &grids[0].dissipated),
            gap(&got.dissipated, &grids[1].dissipated)
        );
        println!(
            "{name}: {:.1} s; vs GL {d:.2e}; dissipated vs GL's {work:.1e} of E0; E0 {e0_run:.6e} vs {e0:.6e}; energy balance {balance:.1e}",
            t0.elapsed().as_secs_f64()
        );
        assert!(d < 5e-5, "{name}: {d:e} from the GL solution");
        assert!(
            work < 2e-6,
            "{name}: damping's work {work:e} of E0 from the GL solution's"
        );
        assert!(balance < 1e-8, "{name}: energy balance {balance:e}");
        assert!(
            (e0_run - e0).abs() < 1e-12 * e0,
            "{name}: E0 {e0_run} vs {e0}"
        );
    }
    assert!(
        sensitivity > 1000.0 * 5e-5,
        "the products' histories matter here: {sensitivity:e}"
    );
    assert!(closes < 1e-6, "the GL solution's energy balance {closes:e}");
    let dissipated = truth.dissipated.last().expect("samples") / e0;
    assert!(dissipated > 0.1, "the damping works: {dissipated:e} of E0");
}
