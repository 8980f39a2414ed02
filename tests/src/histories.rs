//! Sampled histories (t, value) of the spin-up scenes: run a scene file through the driver
//! and compare histories sample by sample.

use std::path::Path;

use model_runtime::driver::{self, RunOptions};

/// A CSV with a header row of channel names and rows of numbers, as the driver writes
/// `timeseries.csv` and `scenes/reference/` holds: read here, separately from the
/// program's own readers.
pub struct Csv {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Csv {
    /// Read `path`, panicking with its name on a missing file, column or number.
    pub fn read(path: &Path) -> Csv {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let mut lines = text.lines();
        let header = lines
            .next()
            .unwrap_or_else(|| panic!("{}: no header", path.display()))
            .split(',')
            .map(str::to_string)
            .collect();
        let rows = lines
            .map(|l| {
                l.split(',')
                    .map(|x| {
                        x.parse()
                            .unwrap_or_else(|_| panic!("not a number: {x} in {l}"))
                    })
                    .collect()
            })
            .collect();
        Csv { header, rows }
    }

    /// Index of a column, panicking with the header when there is none.
    pub fn index(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header))
    }

    /// One column's values.
    pub fn column(&self, name: &str) -> Vec<f64> {
        let j = self.index(name);
        self.rows.iter().map(|r| r[j]).collect()
    }

    /// (t, value) of one column.
    pub fn history(&self, name: &str) -> Vec<(f64, f64)> {
        let (t, j) = (self.index("t"), self.index(name));
        self.rows.iter().map(|r| (r[t], r[j])).collect()
    }
}

/// Largest |a − b| over the samples, after checking that the sample times agree.
pub fn max_diff(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    assert_eq!(a.len(), b.len(), "sample counts");
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            assert!((x.0 - y.0).abs() < 1e-9, "sample times {} and {}", x.0, y.0);
            (x.1 - y.1).abs()
        })
        .fold(0.0, f64::max)
}

/// Largest |a − b| over two columns sampled at the same times.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "sample counts");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Differences of one column between three successively refined runs, (|coarse − mid|,
/// |mid − fine|): the pair an observed order of convergence is read from.
pub fn successive_diffs(coarse: &[f64], mid: &[f64], fine: &[f64]) -> (f64, f64) {
    (max_abs_diff(coarse, mid), max_abs_diff(mid, fine))
}

/// The mode counts of a compiled model's variants (its fields' count where they agree,
/// read off `field`), from the installed registry.
pub fn compiled_counts(model: &str, field: &str) -> Vec<usize> {
    model_runtime::registry::find_model(model)
        .unwrap_or_else(|e| panic!("{e}"))
        .variants
        .iter()
        .filter_map(|v| v.modes_map().get(field).copied())
        .collect()
}

/// One line of a run's validity monitor for a test's output: the largest pruned-term
/// ratio, when and which term, its bound, and what the sampling cost.
pub fn validity_line(
    v: &model_runtime::driver::ValiditySummary,
    integration_wall_s: f64,
) -> String {
    format!(
        "max pruned ratio {:?} at t = {:?}: {:?} (bound {:?}); {} terms, {} of {} samples, {:.4} s of {:.3} s",
        v.max_pruned_ratio,
        v.max_pruned_ratio_t,
        v.max_pruned_ratio_term,
        v.max_pruned_ratio_bound,
        v.pruned_terms,
        v.pruned_samples,
        v.samples,
        v.pruned_wall_s,
        integration_wall_s,
    )
}

/// Largest |value|.
pub fn peak(h: &[(f64, f64)]) -> f64 {
    h.iter().map(|s| s.1.abs()).fold(0.0, f64::max)
}

/// Largest |value| from `from` on (the vibration left once the spin is steady).
pub fn residual(h: &[(f64, f64)], from: f64) -> f64 {
    h.iter()
        .filter(|s| s.0 >= from)
        .map(|s| s.1.abs())
        .fold(0.0, f64::max)
}

/// What a driver run of a scene gives.
pub struct SceneRun {
    /// (t, v_tip) from the run's CSV.
    pub v_tip: Vec<(f64, f64)>,
    pub rhs_evals: u64,
    pub integration_wall_s: f64,
}

/// `scenes/<scene>` with its model replaced by `model` and 8 modes per field, run by the
/// driver (default options) into `dir`.
pub fn run_scene_8(scene: &str, model: &str, dir: &Path) -> SceneRun {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenes")
        .join(scene);
    let text = std::fs::read_to_string(&path).expect("scene file");
    for line in ["modes = { v = 4, w = 4 }", "model = \"flexible_arm\"\n"] {
        assert_eq!(text.matches(line).count(), 1, "{scene}: `{line}`");
    }
    let text = text
        .replace("modes = { v = 4, w = 4 }", "modes = { v = 8, w = 8 }")
        .replace(
            "model = \"flexible_arm\"\n",
            &format!("model = \"{model}\"\n"),
        );
    model_runtime::registry::install(models::MODELS);
    let mut sc = driver::parse(&text, scene).unwrap_or_else(|e| panic!("{}", e.render()));
    sc.output.dir = dir.join(format!("{model}-{scene}"));
    sc.output.plots = false;
    let report = driver::run_scene(&sc, &RunOptions::default())
        .unwrap_or_else(|e| panic!("run of {scene} on {model} failed: {e}"));
    let v_tip = Csv::read(&report.dir.join("timeseries.csv")).history("v_tip");
    SceneRun {
        v_tip,
        rhs_evals: report.summary.rhs_evals,
        integration_wall_s: report.summary.integration_wall_s,
    }
}
