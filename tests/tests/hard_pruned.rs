//! Issue 14: the pruned-term ratio of a *compiled* run. The generated model describes its
//! kept and dropped terms as term tables (`model_core::terms`, emitted by
//! `model_gen::codegen::pruned_code`); the interpreter (`model-preview`) evaluates the same
//! dropped terms from the engine's layouts. Two methods, one answer.

use std::path::PathBuf;

use model_runtime::driver::{self, RunOptions, RunStatus};
use model_runtime::model::{Basis, Model, Point};
use workspace_tests::models::Arm4;

fn preview() -> model_preview::preview::PreviewSpec {
    model_preview::preview::PreviewSpec::load(&workspace_tests::spec_path("flexible_arm.kane"))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// `rule (path:line:col)` -> (rule, `:line:col)`): the compiled model names its spec by file
/// name, the preview by the path it was given.
fn rule_and_place(rule: &str) -> (&str, &str) {
    let (text, place) = rule.rsplit_once(" (").unwrap_or((rule, ""));
    let colon = place.find(".kane:").map_or(place.len(), |k| k + 5);
    (text, &place[colon..])
}

/// At generic states (every coordinate, rate, acceleration, input and D^α q non-zero),
/// the compiled model's ratios equal the interpreter's to 1e-10, for every one of the
/// arm's dropped equation terms: the 11 that are an acceleration times a rate included
/// (the interpreter evaluates them now too: nothing is left unevaluated).
#[test]
fn compiled_pruned_ratios_equal_the_interpreters() {
    let preview = preview();
    // Of the 35, seven cannot be evaluated at a state: two hold the jerk of the
    // quasi-static stretch u (ddot(u) of u ~ dot(theta)^2), one the eliminated u itself,
    // four D^alpha of a product of tip values (laid out since products can be damped, but
    // a model keeps a product's history only for its kept terms, and the arm has none).
    assert_eq!(preview.pruned_unevaluated, 7);
    let scene = preview
        .parse_scene(
            "model = \"flexible_arm\"\nmodes = { v = 4, w = 4 }\nduration = 1.0\n",
            "arm.toml",
        )
        .unwrap_or_else(|e| panic!("{e}"));
    let interpreted = preview
        .model(&scene, Basis::Eigenfunctions)
        .unwrap_or_else(|e| panic!("{e}"));
    let desc = Arm4::description();
    let compiled = Arm4::new(&desc.defaults(), Basis::Eigenfunctions).expect("builds");
    let (tc, ti) = (compiled.pruned_terms(), interpreted.pruned_terms());
    assert_eq!(tc.len(), ti.len());
    assert_eq!(tc.len(), 28, "35 dropped equation terms less the 7 above");
    for (c, i) in tc.iter().zip(ti) {
        assert_eq!(
            (&c.equation, &c.term, c.bound),
            (&i.equation, &i.term, i.bound)
        );
        let (rc, ri) = (rule_and_place(&c.rule), rule_and_place(&i.rule));
        assert_eq!(rc, ri, "{} / {}", c.rule, i.rule);
        assert!(c.rule.contains("flexible_arm.kane:"), "{}", c.rule);
    }
    // dot(u) of the quasi-static stretch u ~ dot(theta)^2 is dot(theta)*ddot(theta): an
    // acceleration times rates, which no mass-matrix layout takes; evaluated now.
    let accel_times_rate = tc
        .iter()
        .filter(|t| t.term.contains("dot(theta)*") && t.term.contains("dot(u)"))
        .count();
    assert_eq!(accel_times_rate, 4);
    let dim = desc.dim();
    let mut rng = workspace_tests::Rng(0x5eed_1234);
    let mut worst = 0.0_f64;
    for _ in 0..20 {
        let mut v = |scale: f64| -> Vec<f64> { (0..dim).map(|_| scale * rng.uniform()).collect() };
        let (mut q, u, accel, frac) = (v(0.05), v(1.0), v(10.0), v(0.5));
        q[0] = 1.3;
        let inputs: Vec<f64> = (0..desc.inputs.len()).map(|k| 0.3 + k as f64).collect();
        let at = Point {
            t: 0.0,
            q: &q,
            u: &u,
            inputs: &inputs,
            frac: &frac,
            effects: desc.all_effects(),
        };
        let (mut a, mut b) = (vec![0.0; tc.len()], vec![0.0; tc.len()]);
        compiled
            .pruned_ratios(&at, &accel, &mut a)
            .expect("compiled");
        interpreted
            .pruned_ratios(&at, &accel, &mut b)
            .expect("interpreted");
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            assert!(y.is_finite() && *y > 0.0, "{}: {y}", tc[k].term);
            let rel = (x - y).abs() / y.abs();
            worst = worst.max(rel);
            assert!(
                rel <= 1e-10,
                "{}: compiled {x:e}, interpreted {y:e}",
                tc[k].term
            );
        }
    }
    println!("compiled vs interpreted pruned ratios: max relative difference {worst:.2e}");
    let (q, u, a) = (vec![0.01; dim], vec![0.1; dim], vec![1.0; dim]);
    let inputs = vec![0.0; desc.inputs.len()];
    let at = Point {
        t: 0.0,
        q: &q,
        u: &u,
        inputs: &inputs,
        frac: &u,
        effects: desc.all_effects(),
    };
    let mut r = vec![0.0; tc.len()];
    for (name, m) in [
        ("compiled", &compiled as &dyn Model),
        ("interpreted", &interpreted),
    ] {
        let t0 = std::time::Instant::now();
        for _ in 0..200 {
            m.pruned_ratios(&at, &a, &mut r).expect("ratios");
        }
        println!(
            "{name}: {:.1} us per evaluation",
            t0.elapsed().as_secs_f64() / 200.0 * 1e6
        );
    }
}

/// Pushed to |v|/L ≈ 0.3 the compiled arm warns on its own, naming the term and the rule
/// the interpreter names (tests/tests/hard_gaps.rs): the curvature term that the linear
/// elastic law drops, under `prune all drop 5`, with its place in the spec.
#[test]
fn large_torque_warns_through_the_compiled_model() {
    model_runtime::registry::install(models::MODELS);
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes/hard/large_torque.toml");
    let text = std::fs::read_to_string(&path).expect("scene");
    let mut scene = driver::parse(&text, &path.display().to_string())
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let tmp = tempfile::tempdir().expect("tempdir");
    scene.output.dir = tmp.path().to_path_buf();
    scene.output.plots = false;
    let r = driver::run_scene(&scene, &RunOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(r.summary.status, RunStatus::Completed);
    let v = &r.summary.validity;
    println!(
        "compiled large_torque: {}",
        workspace_tests::histories::validity_line(v, r.summary.integration_wall_s)
    );
    let ratio = v
        .max_pruned_ratio
        .expect("a compiled run reports the ratio");
    let bound = v.max_pruned_ratio_bound.expect("bound");
    assert!(ratio > bound, "{ratio} against {bound}");
    assert_eq!(v.pruned_terms, 28);
    // The interpreter's name of the same term, its path cut to the file's.
    let preview = preview();
    let scene_i = preview
        .parse_scene(&text, &path.display().to_string())
        .unwrap_or_else(|e| panic!("{e}"));
    let interpreted = preview
        .model(&scene_i, Basis::Eigenfunctions)
        .unwrap_or_else(|e| panic!("{e}"));
    let term = v.max_pruned_ratio_term.as_deref().expect("term");
    let same = interpreted
        .pruned_terms()
        .iter()
        .find(|t| term.starts_with(&format!("`{}` in equation {} (", t.term, t.equation)))
        .unwrap_or_else(|| panic!("{term} is not one of the interpreter's terms"));
    // Which curvature term leads depends on the sampled states (the interpreter, at
    // others, found `1/2*E*Iz*v'^2*v''''`): both are the nonlinear curvature of v that
    // the linear elastic law drops, under the same rule.
    assert!(
        same.equation == "v" && same.term.contains("E*Iz*v'"),
        "{term}"
    );
    let (rule, place) = rule_and_place(&same.rule);
    assert!(
        term.contains(rule) && term.contains(&format!("flexible_arm.kane{place}")),
        "{term} against {}",
        same.rule
    );
    assert!(
        r.summary
            .warnings
            .iter()
            .any(|w| w.contains("pruned term") && w.contains("no longer holds")),
        "{:?}",
        r.summary.warnings
    );
}
