//! Fractional damping of a product of coordinates through the whole driver, on a
//! hand-written one-mode model (no generated code): strain ε = q + β q², stress
//! k (ε + κ D^α ε), force −stress · dε/dq. D^α ε = D^α q + β D^α(q²), so the model
//! publishes one product, q·q (`Model::frac_products`), and its forces are linear in
//! frac = (D^α q, D^α q²).
//!
//! Truths: the same equation solved here on a fine grid with the Grünwald–Letnikov sum
//! (nothing of the runtime's operator), Richardson-extrapolated over two grids; the energy
//! balance E(0) − E(t) = ∫ k κ D^α ε · dε/dt dt that the driver's channel integrates.

use std::time::Instant;

use model_runtime::driver::{self, RunOptions, RunReport};
use model_runtime::model::{
    Constraint, CoordinateDesc, EffectDesc, Jacobians, Model, ModelDescription, ModelError,
    ParameterDesc, Point,
};
use model_runtime::registry::CompiledModel;
use model_runtime::scene::Variant;

const K: f64 = 158.0;
// βA = 0.1: the product carries a tenth of the strain, and the motion stays in the well
// around q = 0 (ε also vanishes at q = −1/β, a second well behind the barrier at
// q = −1/(2β), which a larger βA crosses).
const BETA: f64 = 0.5;
const AMPLITUDE: f64 = 0.2;
const DURATION: f64 = 0.5;

struct Oscillator {
    desc: ModelDescription,
    p: Vec<f64>,
    /// Whether the law keeps the product's history (false: β D^α(q²) dropped, the
    /// sensitivity check).
    product: bool,
}

impl Oscillator {
    fn new(kappa: f64, alpha: f64, product: bool) -> Self {
        let param = |name, default, constraint| ParameterDesc {
            name,
            default,
            constraint,
            doc: "",
        };
        Oscillator {
            desc: ModelDescription {
                name: "product_oscillator",
                coordinates: vec![CoordinateDesc {
                    name: "w",
                    count: 1,
                    offset: 0,
                    is_field: true,
                }],
                parameters: vec![
                    param("kappa", kappa, Constraint::NonNegative),
                    param("alpha", alpha, Constraint::UnitInterval),
                ],
                inputs: vec![],
                effects: vec![EffectDesc {
                    name: "internal_damping",
                    doc: "k kappa D^alpha of the strain",
                    carries: vec![],
                    needs: vec![],
                }],
                length_parameter: None,
                field_lengths: vec![],
                alpha_parameter: Some(1),
                deflection_bounds: vec![],
            },
            p: vec![kappa, alpha],
            product,
        }
    }

    /// (ε, dε/dq, D^α ε) at q with frac = (D^α q, D^α q²).
    fn strain(&self, q: f64, frac: &[f64]) -> (f64, f64, f64) {
        let d = frac[0] + if self.product { BETA * frac[1] } else { 0.0 };
        (q + BETA * q * q, 1.0 + 2.0 * BETA * q, d)
    }
}

impl Model for Oscillator {
    fn description(&self) -> &ModelDescription {
        &self.desc
    }
    fn mass_is_constant(&self) -> bool {
        true
    }
    fn mass(&self, _q: &[f64], _effects: u64, m: &mut [f64]) -> Result<(), ModelError> {
        m[0] = 1.0;
        Ok(())
    }
    fn forces(&self, at: &Point, f: &mut [f64]) -> Result<(), ModelError> {
        model_runtime::model::check_len("frac", at.frac.len(), 2)?;
        let (e, de, d) = self.strain(at.q[0], at.frac);
        let damping = if at.effects & 1 != 0 {
            self.p[0] * d
        } else {
            0.0
        };
        f[0] = -K * (e + damping) * de;
        Ok(())
    }
    fn parameters(&self) -> &[f64] {
        &self.p
    }
    fn potential_energy(&self, q: &[f64], _effects: u64) -> Result<f64, ModelError> {
        let e = q[0] + BETA * q[0] * q[0];
        Ok(0.5 * K * e * e)
    }
    /// Analytic, so that the implicit method runs on the composed Jacobian.
    fn force_jacobians(&self, at: &Point, jac: Jacobians) -> Option<Result<(), ModelError>> {
        let (e, de, d) = self.strain(at.q[0], at.frac);
        let kd = if at.effects & 1 != 0 { self.p[0] } else { 0.0 };
        jac.dfdq[0] = -K * (de * de + (e + kd * d) * 2.0 * BETA);
        jac.dfdu[0] = 0.0;
        jac.dfdfrac[0] = -K * kd * de;
        jac.dfdfrac[1] = if self.product {
            -K * kd * BETA * de
        } else {
            0.0
        };
        Some(Ok(()))
    }
    fn frac_products(&self) -> Vec<Vec<usize>> {
        vec![vec![0, 0]]
    }
}

fn run(model: &Oscillator, solver: &str, dir: &std::path::Path) -> (RunReport, Vec<(f64, f64)>) {
    let info = model_runtime::registry::describe(
        model.desc.name,
        &model.desc,
        vec![Variant {
            modes: [("w".to_string(), 1)].into_iter().collect(),
        }],
    );
    let text = format!(
        "model = \"product_oscillator\"\nmodes = {{ w = 1 }}\nduration = {DURATION}\n\
         [parameters]\nkappa = {}\nalpha = {}\n[initial]\nw = [{AMPLITUDE}]\n\
         [damping]\nmethod = \"soe\"\ntol = 1e-10\n[solver]\n{solver}\n\
         [output]\ndir = \"{}\"\nevery = 0.01\nplots = false\n",
        model.p[0],
        model.p[1],
        dir.display()
    );
    let scene = model_runtime::scene::parse_scene(&text, "oscillator.toml", &[info])
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let compiled: &'static CompiledModel = Box::leak(Box::new(CompiledModel {
        name: "product_oscillator",
        spec: "",
        variants: &[],
        dissipative_effects: &["internal_damping"],
        fractional_effect: Some("internal_damping"),
        not_compiled: None,
    }));
    let r = driver::run_model(
        &scene,
        model,
        compiled,
        &RunOptions::default(),
        Instant::now(),
    )
    .unwrap_or_else(|e| panic!("run: {e}"));
    let text = std::fs::read_to_string(r.dir.join("timeseries.csv")).expect("csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let (it, iw) = (
        header.iter().position(|h| *h == "t").expect("t"),
        header.iter().position(|h| *h == "w1").expect("w1"),
    );
    let series = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("number")).collect();
            (v[it], v[iw])
        })
        .collect();
    (r, series)
}

/// q'' = f(q, D^α q, D^α q²) by velocity Verlet on a grid of step h, D^α by the
/// Grünwald–Letnikov sum of the signal minus its initial value (Caputo, at rest before
/// 0): first order in h. Returns q at multiples of `every`.
fn grunwald_letnikov(kappa: f64, alpha: f64, h: f64, every: f64) -> Vec<f64> {
    let n = (DURATION / h).round() as usize;
    let mut g = vec![1.0; n + 1];
    for j in 1..=n {
        g[j] = g[j - 1] * (1.0 - (alpha + 1.0) / j as f64);
    }
    let (mut x1, mut x2) = (vec![0.0; n + 1], vec![0.0; n + 1]);
    let q0 = AMPLITUDE;
    let force = |q: f64, d1: f64, d2: f64| {
        let (e, de) = (q + BETA * q * q, 1.0 + 2.0 * BETA * q);
        -K * (e + kappa * (d1 + BETA * d2)) * de
    };
    let frac = |x: &[f64], m: usize| -> f64 {
        (0..=m).map(|j| g[j] * x[m - j]).sum::<f64>() * h.powf(-alpha)
    };
    let (mut q, mut u) = (q0, 0.0);
    let mut a = force(q, 0.0, 0.0);
    let stride = (every / h).round() as usize;
    let mut out = vec![q];
    for m in 1..=n {
        q += h * u + 0.5 * h * h * a;
        x1[m] = q - q0;
        x2[m] = q * q - q0 * q0;
        let a_new = force(q, frac(&x1, m), frac(&x2, m));
        u += 0.5 * h * (a + a_new);
        a = a_new;
        if m % stride == 0 {
            out.push(q);
        }
    }
    out
}

/// The driver's trajectory with the product's history kept matches the independent
/// Grünwald–Letnikov solution, explicit (DOPRI5) and implicit (ESDIRK on the composed
/// Jacobian); dropping the product's history misses it by far more. Measured: DOPRI5
/// 3.1e-7, ESDIRK 1.9e-6 of the amplitude (asserted 2e-5; the two GL grids differ by
/// 3.8e-6 before extrapolation); without the product's history 2.0e-2.
#[test]
fn a_product_of_coordinates_is_damped_as_the_grunwald_letnikov_sum_says() {
    let (kappa, alpha) = (0.05, 0.5);
    let tmp = tempfile::tempdir().expect("tempdir");
    let coarse = grunwald_letnikov(kappa, alpha, 4e-5, 0.01);
    let fine = grunwald_letnikov(kappa, alpha, 2e-5, 0.01);
    // Richardson: the first-order terms cancel.
    let reference: Vec<f64> = coarse.iter().zip(&fine).map(|(c, f)| 2.0 * f - c).collect();
    let gl_error = coarse
        .iter()
        .zip(&fine)
        .fold(0.0_f64, |m, (c, f)| m.max((c - f).abs()));
    let error = |series: &[(f64, f64)]| -> f64 {
        assert_eq!(series.len(), reference.len());
        series
            .iter()
            .zip(&reference)
            .fold(0.0_f64, |m, ((_, q), r)| m.max((q - r).abs()))
            / AMPLITUDE
    };
    let mut errors = Vec::new();
    for (name, solver) in [
        ("dopri5", "method = \"dopri5\"\nrtol = 1e-10\natol = 1e-12"),
        ("esdirk", "method = \"esdirk\"\nrtol = 1e-9\natol = 1e-11"),
    ] {
        let (r, series) = run(
            &Oscillator::new(kappa, alpha, true),
            solver,
            &tmp.path().join(name),
        );
        let e = error(&series);
        println!(
            "{name}: max |q - q_GL| / A = {e:.2e} (GL first-order step change {gl_error:.1e}); {} Jacobians",
            r.summary.jacobian_evals
        );
        errors.push(e);
        assert!(
            e < 2e-5,
            "{name}: {e:e} from the Grünwald–Letnikov solution"
        );
    }
    let (_, without) = run(
        &Oscillator::new(kappa, alpha, false),
        "method = \"dopri5\"\nrtol = 1e-10\natol = 1e-12",
        &tmp.path().join("without"),
    );
    let e = error(&without);
    println!("without the product's history: {e:.2e}");
    assert!(e > 100.0 * errors[0], "the product's history matters here");
}

/// E(0) − E(t) is the work the damping did: the driver's dissipation channel closes the
/// balance with the product's history in it, for the fractional law and for α = 1.
/// Measured: relative balance errors 1.8e-11 (α = 0.5) and 7.7e-11 (α = 1).
#[test]
fn the_energy_balance_closes_with_the_product_damping() {
    let tmp = tempfile::tempdir().expect("tempdir");
    for alpha in [0.5, 1.0] {
        let (r, _) = run(
            &Oscillator::new(0.05, alpha, true),
            "method = \"dopri5\"\nrtol = 1e-10\natol = 1e-12",
            &tmp.path().join(format!("a{alpha}")),
        );
        let s = &r.summary;
        let dissipated = s.dissipated_j["internal_damping"];
        let drop = s.energy_initial_j - s.energy_final_j;
        println!(
            "alpha = {alpha}: energy drop {drop:.6e} J, dissipated {dissipated:.6e} J, balance error {:.1e}",
            s.energy_balance_error
        );
        assert!(dissipated > 0.05 * s.energy_initial_j, "the damping works");
        assert!(
            (drop - dissipated).abs() < 1e-8 * s.energy_initial_j,
            "alpha = {alpha}: drop {drop} vs dissipated {dissipated}"
        );
        assert!(s.energy_balance_error < 1e-7);
    }
}
