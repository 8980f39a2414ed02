//! `flexarm`: run scenes on the models compiled from `specs/`.
//!
//! Exit codes: 0 success, 1 the scene or the run failed, 2 a command-line mistake.

use model_runtime::output::stderr_line;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use model_runtime::driver::{self, DriverError, RunOptions};
use model_runtime::model::Basis;
use model_runtime::output::format_value;
use model_runtime::scene::Scene;

mod sweep;

/// The example scenes, embedded so that `flexarm` works from any directory; the files in
/// `scenes/` are the same text.
const EXAMPLES: &[(&str, &str)] = &[
    ("default", include_str!("../../scenes/default.toml")),
    ("spinup", include_str!("../../scenes/spinup.toml")),
    ("spinup_4", include_str!("../../scenes/spinup_4.toml")),
    ("planar", include_str!("../../scenes/planar.toml")),
    (
        "vertical_move",
        include_str!("../../scenes/vertical_move.toml"),
    ),
    (
        "pick_and_place",
        include_str!("../../scenes/pick_and_place.toml"),
    ),
    (
        "viscoelastic",
        include_str!("../../scenes/viscoelastic.toml"),
    ),
    (
        "double_pendulum",
        include_str!("../../scenes/double_pendulum.toml"),
    ),
    ("rayleigh", include_str!("../../scenes/rayleigh.toml")),
    ("torsion", include_str!("../../scenes/torsion.toml")),
    (
        "torsion_modes",
        include_str!("../../scenes/torsion_modes.toml"),
    ),
    (
        "torsion_damped",
        include_str!("../../scenes/torsion_damped.toml"),
    ),
    (
        "two_link_slew",
        include_str!("../../scenes/two_link_slew.toml"),
    ),
    (
        "two_link_modes",
        include_str!("../../scenes/two_link_modes.toml"),
    ),
    (
        "two_link_3d_slew",
        include_str!("../../scenes/two_link_3d_slew.toml"),
    ),
];

/// Simulate the models compiled from specs/ (`flexarm models` lists them).
///
/// SCENE is a scene file (docs/scenes.md) or the name of an example (`flexarm scenes`).
/// Without a command, runs the embedded default scene (same as `flexarm run`).
#[derive(Parser)]
#[command(name = "flexarm", version)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Integrate a scene; writes timeseries.csv, plots and summary.json into the scene's
    /// output directory.
    Run {
        /// Scene file or example name (default: the embedded default scene).
        scene: Option<String>,
        #[command(flatten)]
        basis: BasisArg,
        /// No progress bar on standard error.
        #[arg(long)]
        no_progress: bool,
        /// Run this spec through the engine's interpreter instead of a compiled model: no
        /// build (needs `--features preview`).
        #[arg(long, value_name = "FILE")]
        spec: Option<String>,
        /// Stop the run as failed after this much wall-clock time, keeping what it
        /// computed (overrides the scene's `[limits] max_wall_s`).
        #[arg(long, value_name = "SECONDS")]
        max_wall: Option<f64>,
    },
    /// Natural frequencies at the scene's initial state (prescribed coordinates held to
    /// their motion).
    Modes {
        scene: String,
        #[command(flatten)]
        basis: BasisArg,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Linearize this spec through the engine's interpreter instead of a compiled
        /// model, as `run --spec` does (needs `--features preview`).
        #[arg(long, value_name = "FILE")]
        spec: Option<String>,
    },
    /// A, B of the linearization at t = 0, as CSV with a JSON description.
    Linearize {
        scene: String,
        /// Output directory (default: the scene's output directory).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        #[command(flatten)]
        basis: BasisArg,
    },
    /// Per effect: its cost in the right-hand side and what turning it off changes (runs
    /// the scene once per effect; table also in DIR/effects.md, plot in DIR/effects.svg).
    Effects {
        scene: String,
        #[command(flatten)]
        basis: BasisArg,
    },
    /// Work-precision study of a scene over every accuracy knob (model, modes, integrator ×
    /// tolerance, effects, fractional kernel, the ordering's pruning depth), errors against
    /// the scene's `[study] reference` or the most refined setting; writes study.md,
    /// study.json and SVG plots.
    Study {
        scene: String,
        /// Name the cheapest setting whose max relative error is at most TOL.
        #[arg(long, value_name = "TOL")]
        target: Option<f64>,
        /// Knobs to sweep (model, modes, solver, grid, effects, kernel, ordering; default:
        /// all; `ordering` needs `--features preview`).
        #[arg(long, value_delimiter = ',', value_name = "KNOB,...")]
        knobs: Vec<String>,
        /// The spec the `ordering` knob rebuilds at other pruning depths (default: the
        /// scene's model's spec, `specs/NAME.kane` from the current directory or beside
        /// the scene's folder).
        #[arg(long, value_name = "FILE")]
        spec: Option<PathBuf>,
        /// Depth shifts of the `ordering` knob (default: -2,-1,0,1,2,3).
        #[arg(
            long,
            value_delimiter = ',',
            value_name = "SHIFT,...",
            allow_negative_numbers = true
        )]
        shifts: Vec<i32>,
        /// Output directory (default: runs/study/SCENE).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Timed runs per setting (the median counts).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Channels to compare (default: the reference's, or the tip deflections).
        #[arg(long, value_delimiter = ',', value_name = "CHANNEL,...")]
        channels: Vec<String>,
        /// No progress bar on standard error.
        #[arg(long)]
        no_progress: bool,
    },
    /// Run the scene over every case of a grid (TOML: `[[axis]]` tables, their product,
    /// or `[[case]]` tables); writes sweep.csv (one row per case: its values, status,
    /// peak and residual tip deflections, settling times, energy error, error) and
    /// sweep.svg.
    Sweep {
        scene: String,
        /// The grid file (docs/python.md, "Sweeps").
        #[arg(long, value_name = "FILE")]
        grid: PathBuf,
        /// Output directory (default: runs/sweep/SCENE).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Run only part K of N of the cases (those with index K-1 modulo N), for job
        /// arrays; writes sweep.part-K-of-N.csv.
        #[arg(long, value_name = "K/N", value_parser = sweep::parse_part)]
        part: Option<sweep::Part>,
        #[command(flatten)]
        basis: BasisArg,
    },
    /// List the example scenes.
    Scenes,
    /// List the compiled models: variants, coordinates, fields, parameters, effects.
    Models,
}

#[derive(clap::Args)]
struct BasisArg {
    /// Admissible functions of the modal fields.
    #[arg(long, value_enum, default_value_t = BasisChoice::Eigenfunctions)]
    basis: BasisChoice,
}

#[derive(Clone, Copy, ValueEnum)]
enum BasisChoice {
    Eigenfunctions,
    Polynomials,
}

impl From<&BasisArg> for Basis {
    fn from(b: &BasisArg) -> Basis {
        match b.basis {
            BasisChoice::Eigenfunctions => Basis::Eigenfunctions,
            BasisChoice::Polynomials => Basis::Polynomials,
        }
    }
}

/// Already rendered for people; exit code 1 (usage mistakes are clap's, exit code 2).
struct Failure(String);

impl From<DriverError> for Failure {
    fn from(e: DriverError) -> Self {
        Failure(format!("error: {e}"))
    }
}

fn main() -> ExitCode {
    // A full disk or a closed pipe ends with a message and exit 1, not a panic.
    model_runtime::output::stdout::guard(cli)
}

fn cli() -> ExitCode {
    model_runtime::registry::install(models::MODELS);
    let command = Cli::parse().command.unwrap_or(Command::Run {
        scene: None,
        basis: BasisArg {
            basis: BasisChoice::Eigenfunctions,
        },
        no_progress: false,
        spec: None,
        max_wall: None,
    });
    let result = match command {
        Command::Run {
            scene,
            basis,
            no_progress,
            spec,
            max_wall,
        } => cmd_run(
            scene.as_deref(),
            (&basis).into(),
            !no_progress,
            spec.as_deref(),
            max_wall,
        ),
        Command::Modes {
            scene,
            basis,
            json,
            spec,
        } => match spec {
            Some(spec) => preview::modes(&scene, &spec, (&basis).into(), json),
            None => cmd_modes(&scene, (&basis).into(), json),
        },
        Command::Linearize { scene, out, basis } => cmd_linearize(&scene, out, (&basis).into()),
        Command::Effects { scene, basis } => cmd_effects(&scene, (&basis).into()),
        Command::Study {
            scene,
            target,
            knobs,
            spec,
            shifts,
            out,
            repeats,
            channels,
            no_progress,
        } => cmd_study(
            &scene,
            target,
            &knobs,
            (spec, shifts),
            out,
            repeats,
            channels,
            !no_progress,
        ),
        Command::Sweep {
            scene,
            grid,
            out,
            part,
            basis,
        } => sweep::cmd_sweep(&scene, &grid, out, part, (&basis).into()),
        Command::Scenes => cmd_scenes(),
        Command::Models => {
            print!("{}", model_runtime::registry::listing());
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure(m)) => {
            stderr_line!("{}", m.trim_end());
            ExitCode::from(1)
        }
    }
}

fn example(name: &str) -> Option<(&'static str, &'static str)> {
    let stem = name
        .strip_prefix("scenes/")
        .unwrap_or(name)
        .strip_suffix(".toml")
        .unwrap_or_else(|| name.strip_prefix("scenes/").unwrap_or(name));
    EXAMPLES.iter().find(|(n, _)| *n == stem).copied()
}

/// A scene argument's text and the file name its messages use: a scene file, or the name
/// of an embedded example.
fn scene_source(arg: Option<&str>) -> Result<(String, String), Failure> {
    let arg = arg.unwrap_or("default");
    let path = Path::new(arg);
    // Whatever exists is the user's file, a directory or FIFO included: the reader says
    // what it is rather than "no scene file".
    if path.exists() {
        return model_runtime::scene::read_scene_text(path)
            .map(|t| (t, arg.to_string()))
            .map_err(|e| Failure(e.render()));
    }
    match example(arg) {
        Some((name, text)) => Ok((text.to_string(), format!("scenes/{name}.toml"))),
        None => Err(no_scene(arg)),
    }
}

fn no_scene(arg: &str) -> Failure {
    Failure(format!(
        "error: no scene file `{arg}`, and no example of that name; examples: {}",
        EXAMPLES
            .iter()
            .map(|(n, _)| *n)
            .collect::<Vec<_>>()
            .join(", ")
    ))
}

/// A scene file if it exists, else an embedded example of that name.
fn load_scene(arg: Option<&str>) -> Result<Scene, Failure> {
    let render = |e: model_runtime::scene::SceneErrors| Failure(e.render());
    let arg = arg.unwrap_or("default");
    let path = Path::new(arg);
    if path.exists() {
        return driver::load(path).map_err(render);
    }
    match example(arg) {
        Some((name, text)) => driver::parse(text, &format!("scenes/{name}.toml")).map_err(render),
        None => Err(no_scene(arg)),
    }
}

fn cmd_run(
    scene: Option<&str>,
    basis: Basis,
    progress: bool,
    spec: Option<&str>,
    max_wall: Option<f64>,
) -> Result<(), Failure> {
    let options = RunOptions {
        basis,
        progress,
        interruptible: true,
    };
    if let Some(s) = max_wall.filter(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(Failure(format!(
            "error: --max-wall {s}: give a positive number of seconds, e.g. 3600"
        )));
    }
    if let Some(spec) = spec {
        return preview::run(scene, spec, &options, max_wall);
    }
    let mut scene = load_scene(scene)?;
    if max_wall.is_some() {
        scene.limits.max_wall_s = max_wall;
    }
    stderr_line!(
        "running {} ({} {}, {} s, {})",
        scene.name,
        scene.model,
        variant_text(&scene),
        scene.duration,
        solver_text(&scene)
    );
    let report = match driver::run_scene(&scene, &options) {
        Ok(r) => r,
        Err(DriverError::RunFailed {
            message,
            dir,
            summary,
        }) => {
            for w in &summary.warnings {
                stderr_line!("warning: {w}");
            }
            return Err(Failure(format!(
                "error: {message}\nthe files in {} hold everything computed up to then; summary.json is marked failed",
                dir.display()
            )));
        }
        Err(e) => return Err(e.into()),
    };
    print_report(&scene, &report);
    Ok(())
}

/// What `run` prints after a run: counts, peaks, the energy balance, where the files are.
fn print_report(scene: &Scene, report: &driver::RunReport) {
    let s = &report.summary;
    println!(
        "{}: {} steps ({} rejected), {} right-hand sides, {:.3} s wall ({:.3} s integrating)",
        scene.name, s.steps, s.rejected_steps, s.rhs_evals, s.wall_s, s.integration_wall_s
    );
    for (key, value) in &s.signals {
        if let Some(name) = key.strip_prefix("max_abs_").filter(|k| !k.ends_with("_t")) {
            let t = s
                .signals
                .get(&format!("{key}_t"))
                .copied()
                .unwrap_or(f64::NAN);
            let fin = s
                .signals
                .get(&format!("final_{name}"))
                .copied()
                .unwrap_or(f64::NAN);
            println!("  max |{name}| = {value:.6e} at t = {t:.4} s; final {fin:.6e}");
        }
    }
    println!(
        "  energy balance error {:.2e} (max |residual| {:.2e} J of scale {:.3e} J)",
        s.energy_balance_error, s.energy_balance_error_abs_j, s.energy_balance_scale_j
    );
    for w in &s.warnings {
        stderr_line!("warning: {w}");
    }
    println!("  results in {}", report.dir.display());
}

fn cmd_modes(scene: &str, basis: Basis, json: bool) -> Result<(), Failure> {
    let scene = load_scene(Some(scene))?;
    let (plan, lin) = driver::linearize_scene(&scene, basis)?;
    print_modes(&scene, &plan, &lin, json)
}

/// The unknown that dominates mode `k` of `fr`, and what it belongs to: its field for a
/// modal coordinate (`v3` of `v`), else the coordinate itself.
fn dominant<'p>(
    plan: &'p driver::Plan,
    fr: &driver::Frequencies,
    k: usize,
) -> (&'p str, &'p str, f64) {
    let Some(&(i, share)) = fr.dominant.get(k) else {
        return ("", "", f64::NAN);
    };
    let name = plan.free.get(i).map_or("", |&j| plan.names[j].as_str());
    let field = plan
        .fields
        .iter()
        .map(|(f, _)| f.as_str())
        .filter(|f| {
            name.strip_prefix(f)
                .is_some_and(|rest| !rest.is_empty() && rest.bytes().all(|b| b.is_ascii_digit()))
        })
        .max_by_key(|f| f.len())
        .unwrap_or(name);
    (name, field, share)
}

/// What `modes` prints for a linearized scene: a table, or JSON.
fn print_modes(
    scene: &Scene,
    plan: &driver::Plan,
    lin: &driver::Linearization,
    json: bool,
) -> Result<(), Failure> {
    let fr = driver::scene_frequencies(scene, plan, lin)?;
    if json {
        let modes: Vec<serde_json::Value> = fr
            .frequencies_rad_s
            .iter()
            .enumerate()
            .map(|(k, w)| {
                let (name, field, share) = dominant(plan, &fr, k);
                serde_json::json!({
                    "omega_rad_s": w,
                    "f_hz": w / (2.0 * std::f64::consts::PI),
                    "field": field,
                    "dominant": name,
                    "dominant_share": share,
                })
            })
            .collect();
        let text = serde_json::to_string_pretty(&serde_json::json!({
            "frequencies_rad_s": fr.frequencies_rad_s,
            "frequencies_hz": fr.frequencies_rad_s.iter().map(|w| w / (2.0 * std::f64::consts::PI)).collect::<Vec<_>>(),
            "modes": modes,
            "unknowns": plan.free.iter().map(|&i| plan.names[i].clone()).collect::<Vec<_>>(),
            "stiffness_asymmetry": fr.stiffness_asymmetry,
            "state_space_eigenvalues": fr.state_space_eigenvalues,
            "notes": lin.notes,
        }))
        .map_err(|e| Failure(format!("error: {e}")))?;
        println!("{text}");
        return Ok(());
    }
    println!(
        "{}: natural frequencies at t = 0 ({} unknowns: {})",
        scene.name,
        plan.n_free(),
        plan.free
            .iter()
            .map(|&i| plan.names[i].as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "{:>4} {:>16} {:>14}  mostly (share of the mode's kinetic energy)",
        "#", "omega (rad/s)", "f (Hz)"
    );
    for (k, w) in fr.frequencies_rad_s.iter().enumerate() {
        let note = if *w == 0.0 {
            "  rigid body"
        } else if *w < 0.0 {
            "  divergent: -sqrt(-lambda)"
        } else {
            ""
        };
        let (name, _, share) = dominant(plan, &fr, k);
        println!(
            "{:>4} {:>16.6} {:>14.6}  {name} ({:.0} %){note}",
            k + 1,
            w,
            w / (2.0 * std::f64::consts::PI),
            100.0 * share
        );
    }
    if fr.stiffness_asymmetry > 1e-8 {
        println!(
            "note: the tangent stiffness is not symmetric (relative asymmetry {:.1e}); its symmetric part was used",
            fr.stiffness_asymmetry
        );
    }
    for n in &lin.notes {
        println!("note: {n}");
    }
    Ok(())
}

fn write_matrix(
    path: &Path,
    m: &nalgebra::DMatrix<f64>,
    columns: &[String],
    rows: &[String],
) -> Result<(), Failure> {
    let mut text = String::from("row");
    for c in columns {
        text.push(',');
        text.push_str(c);
    }
    text.push('\n');
    for i in 0..m.nrows() {
        text.push_str(&rows[i]);
        for j in 0..m.ncols() {
            text.push(',');
            format_value(m[(i, j)], &mut text);
        }
        text.push('\n');
    }
    std::fs::write(path, text).map_err(|e| Failure(format!("error: {}: {e}", path.display())))
}

fn cmd_linearize(scene: &str, out: Option<PathBuf>, basis: Basis) -> Result<(), Failure> {
    let scene = load_scene(Some(scene))?;
    let (plan, lin) = driver::linearize_scene(&scene, basis)?;
    let dir = out.unwrap_or_else(|| scene.output.dir.clone());
    std::fs::create_dir_all(&dir).map_err(|e| Failure(format!("error: {}: {e}", dir.display())))?;
    let derivs: Vec<String> = lin
        .state_names
        .iter()
        .map(|s| format!("d({s})/dt"))
        .collect();
    write_matrix(&dir.join("A.csv"), &lin.a, &lin.state_names, &derivs)?;
    write_matrix(&dir.join("B.csv"), &lin.b, &lin.input_names, &derivs)?;
    let fr = driver::scene_frequencies(&scene, &plan, &lin)?;
    let q0: serde_json::Map<String, serde_json::Value> = plan
        .names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.clone(), serde_json::json!([plan.q0[i], plan.u0[i]])))
        .collect();
    let meta = serde_json::json!({
        "scene": scene.name,
        "t": lin.t,
        "form": "d/dt x = A x + B u, x = (unknowns, their rates), u = inputs; deviations from the operating point",
        "state": lin.state_names,
        "inputs": lin.input_names,
        "operating_point_position_rate": q0,
        "prescribed": plan.held.iter().filter(|h| h.prescribed).map(|h| plan.names[h.index].clone()).collect::<Vec<_>>(),
        "effects_on": plan.effects_on(),
        "frequencies_rad_s": fr.frequencies_rad_s,
        "notes": lin.notes,
    });
    model_runtime::output::write_json_atomic(&dir.join("linearization.json"), &meta)
        .map_err(|e| Failure(format!("error: {e}")))?;
    println!(
        "{}: A ({n}x{n}), B ({n}x{m}) written to {}/A.csv, B.csv, linearization.json",
        scene.name,
        dir.display(),
        n = lin.a.nrows(),
        m = lin.b.ncols()
    );
    Ok(())
}

fn cmd_effects(scene: &str, basis: Basis) -> Result<(), Failure> {
    let scene = load_scene(Some(scene))?;
    // Before the timings, so that an interrupt during them is heard too.
    if let Err(e) = driver::interrupt::install() {
        stderr_line!("warning: Ctrl-C will not stop this study cleanly: {e}");
    }
    let options = RunOptions {
        basis,
        progress: false,
        interruptible: true,
    };
    stderr_line!(
        "effects of {}: timing the right-hand side, then one run per effect that is on",
        scene.name
    );
    let study = driver::effect_study::study_effects(&scene, &options)?;
    let table = driver::effect_study::render_markdown(&study);
    print!("{table}");
    let path = study.dir.join("effects.md");
    std::fs::write(&path, &table)
        .map_err(|e| Failure(format!("error: {}: {e}", path.display())))?;
    match driver::effect_study::write_plot(&study)? {
        Some(plot) => println!("\n(written to {} and {})", path.display(), plot.display()),
        None => println!("\n(written to {}; no plot: no effects)", path.display()),
    }
    if study.interrupted {
        let left: Vec<&str> = study
            .rows
            .iter()
            .filter(|r| {
                matches!(&r.influence, driver::effect_study::Outcome::NotPossible(w)
                    if w == driver::effect_study::NOT_RUN_INTERRUPTED)
            })
            .map(|r| r.name.as_str())
            .collect();
        return Err(Failure(format!(
            "error: interrupted: the table holds the effects measured before; not measured: {}",
            if left.is_empty() {
                "none".to_string()
            } else {
                left.join(", ")
            }
        )));
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn cmd_study(
    scene: &str,
    target: Option<f64>,
    knobs: &[String],
    (spec, shifts): (Option<PathBuf>, Vec<i32>),
    out: Option<PathBuf>,
    repeats: usize,
    channels: Vec<String>,
    progress: bool,
) -> Result<(), Failure> {
    use model_runtime::study;
    let fail = |e: study::StudyError| Failure(format!("error: {e}"));
    if let Some(t) = target.filter(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(Failure(format!(
            "error: --target {t}: give a positive relative error, e.g. 1e-3"
        )));
    }
    let (text, file) = scene_source(Some(scene))?;
    let named = !knobs.is_empty();
    let knobs = if knobs.is_empty() {
        study::Knob::ALL.to_vec()
    } else {
        knobs
            .iter()
            .map(|k| study::Knob::parse(k))
            .collect::<Result<_, _>>()
            .map_err(fail)?
    };
    let stem = Path::new(&file)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into());
    let orderings = if knobs.contains(&study::Knob::Ordering) {
        preview::orderings(&text, &file, spec.as_deref(), named)?
    } else {
        None
    };
    let options = study::StudyOptions {
        orderings,
        ordering_shifts: if shifts.is_empty() {
            study::ORDERING_SHIFTS.to_vec()
        } else {
            shifts
        },
        knobs,
        target,
        out: out.unwrap_or_else(|| PathBuf::from("runs/study").join(stem)),
        repeats,
        progress,
        channels: (!channels.is_empty()).then_some(channels),
        ..study::StudyOptions::default()
    };
    stderr_line!(
        "study of {file}: knobs {}, {} timed runs per setting",
        options
            .knobs
            .iter()
            .map(|k| k.name())
            .collect::<Vec<_>>()
            .join(", "),
        options.repeats
    );
    if let Err(e) = driver::interrupt::install() {
        stderr_line!("warning: Ctrl-C will not stop this study cleanly: {e}");
    }
    let report = study::study(&text, &file, &options).map_err(fail)?;
    print!("{}", study::render_markdown(&report));
    println!(
        "\n(written to {}: study.md, study.json, work_precision_wall.svg, work_precision_rhs.svg)",
        report.out.display()
    );
    let left: Vec<&str> = report
        .rows
        .iter()
        .filter(|r| r.status == study::NOT_RUN_INTERRUPTED)
        .map(|r| r.setting.label.as_str())
        .collect();
    if !left.is_empty() {
        return Err(Failure(format!(
            "error: interrupted: the study holds the settings that finished; not run ({}): {}",
            left.len(),
            left.join(", ")
        )));
    }
    Ok(())
}

fn cmd_scenes() -> Result<(), Failure> {
    println!("example scenes (files in scenes/, also embedded: `flexarm run NAME`):");
    for (name, text) in EXAMPLES {
        let desc = match driver::parse(text, &format!("scenes/{name}.toml")) {
            Ok(s) => format!(
                "{} [{} {}, {} s]",
                s.description.unwrap_or_default(),
                s.model,
                variant_text_modes(&s.modes),
                s.duration
            ),
            // One line per scene: the first error and its help (for a model left out of
            // this build, the feature that compiles it).
            Err(e) => match e.first() {
                Some(first) if !first.help().is_empty() => format!(
                    "(does not validate: {}; help: {})",
                    first.message(),
                    first.help()
                ),
                Some(first) => format!("(does not validate: {})", first.message()),
                None => format!("(does not validate: {e})"),
            },
        };
        println!("  {name:<16} {desc}");
    }
    Ok(())
}

fn variant_text(scene: &Scene) -> String {
    variant_text_modes(&scene.modes)
}

fn variant_text_modes(modes: &std::collections::BTreeMap<String, usize>) -> String {
    let parts: Vec<String> = modes.iter().map(|(k, v)| format!("{k} = {v}")).collect();
    format!("{{ {} }}", parts.join(", "))
}

fn solver_text(scene: &Scene) -> String {
    use model_runtime::scene::Solver;
    match scene.solver {
        Solver::Rk4 { dt } => format!("rk4, dt = {dt}"),
        Solver::Dopri5 { rtol, atol, .. } => format!("dopri5, rtol = {rtol:e}, atol = {atol:e}"),
        Solver::Esdirk { rtol, atol, .. } => format!("esdirk, rtol = {rtol:e}, atol = {atol:e}"),
        Solver::GeneralizedAlpha { dt, rho_inf } => {
            format!("generalized-alpha, dt = {dt}, rho_inf = {rho_inf}")
        }
    }
}

/// `run --spec FILE`: the preview path (crate model-preview, feature `preview`).
#[cfg(feature = "preview")]
mod preview {
    use std::path::Path;
    use std::time::Instant;

    use model_preview::preview::{rhs_cost, PreviewSpec};
    use model_runtime::driver::{self, RunOptions};
    use model_runtime::model::{Basis, Model};
    use model_runtime::output::stderr_line;
    use model_runtime::scene::Scene;

    use super::{print_modes, print_report, scene_source, Failure};

    fn fail(e: impl std::fmt::Display) -> Failure {
        Failure(format!("error: {e}"))
    }

    /// The spec and the scene read against it.
    fn load(scene: Option<&str>, spec: &str) -> Result<(PreviewSpec, Scene), Failure> {
        let preview = PreviewSpec::load(Path::new(spec)).map_err(fail)?;
        let (text, file) = scene_source(scene)?;
        let scene = preview.parse_scene(&text, &file).map_err(|e| match e {
            model_preview::preview::PreviewError::Scene(e) => Failure(e.render()),
            other => fail(other),
        })?;
        Ok((preview, scene))
    }

    /// The `ordering` knob's engine: `spec`, or the scene's model's spec file.
    pub fn orderings(
        text: &str,
        file: &str,
        spec: Option<&Path>,
        _explicit: bool,
    ) -> Result<Option<std::sync::Arc<dyn model_runtime::study::Orderings>>, Failure> {
        let path = match spec {
            Some(p) => p.to_path_buf(),
            None => {
                let scene = driver::parse(text, file).map_err(|e| Failure(e.render()))?;
                let model = model_runtime::registry::find_model(&scene.model).map_err(fail)?;
                let near = Path::new(file)
                    .parent()
                    .and_then(Path::parent)
                    .map(|d| d.join("specs").join(model.spec));
                let here = Path::new("specs").join(model.spec);
                match near.filter(|p| p.is_file()) {
                    Some(p) => p,
                    None if here.is_file() => here,
                    None => {
                        return Err(Failure(format!(
                            "error: the ordering knob rebuilds the spec of `{}`, {}, and \
                             finds it neither in specs/ nor beside the scene's folder; \
                             give it with --spec FILE",
                            scene.model, model.spec
                        )))
                    }
                }
            }
        };
        let o = model_preview::ordering::SpecOrderings::load(&path).map_err(fail)?;
        Ok(Some(std::sync::Arc::new(o)))
    }

    /// `modes --spec FILE`: the frequencies of the interpreted model.
    pub fn modes(scene: &str, spec: &str, basis: Basis, json: bool) -> Result<(), Failure> {
        let (preview, scene) = load(Some(scene), spec)?;
        let model = preview.model(&scene, basis).map_err(fail)?;
        let (plan, lin) = driver::linearize_model(&scene, &model, preview.catalog_entry())?;
        print_modes(&scene, &plan, &lin, json)
    }

    pub fn run(
        scene: Option<&str>,
        spec: &str,
        options: &RunOptions,
        max_wall: Option<f64>,
    ) -> Result<(), Failure> {
        let start = Instant::now();
        let (preview, mut scene) = load(scene, spec)?;
        if max_wall.is_some() {
            scene.limits.max_wall_s = max_wall;
        }
        stderr_line!(
            "previewing {} from {spec} through the interpreter (spec derived in {:.3} s; no compile)",
            scene.name, preview.prepare_s
        );
        let report = preview.run(&scene, options).map_err(fail)?;
        print_report(&scene, &report);
        let wall = start.elapsed().as_secs_f64();
        // The cost ratio at a generic state, against the compiled variant of the same
        // name and mode counts when there is one.
        let model = preview.model(&scene, options.basis).map_err(fail)?;
        let n = model.description().dim();
        let q: Vec<f64> = (0..n).map(|k| 0.01 / (k + 1) as f64).collect();
        let interpreted = rhs_cost(&model, &q, &q, 0.2).map_err(fail)?;
        match driver::build_model(&scene, options.basis) {
            Ok((compiled, _)) if compiled.description().dim() == n => {
                let c = rhs_cost(compiled.as_ref(), &q, &q, 0.2).map_err(fail)?;
                println!(
                    "  preview: {:.2} s wall; right-hand side {:.3} µs interpreted, {:.3} µs compiled ({:.0}x)",
                    wall,
                    interpreted * 1e6,
                    c * 1e6,
                    interpreted / c
                );
            }
            _ => println!(
                "  preview: {wall:.2} s wall; right-hand side {:.3} µs interpreted (no compiled variant of {} at these mode counts to compare)",
                interpreted * 1e6,
                scene.model
            ),
        }
        Ok(())
    }
}

#[cfg(not(feature = "preview"))]
mod preview {
    use model_runtime::driver::RunOptions;
    use model_runtime::model::Basis;

    use super::Failure;

    /// Without the engine the ordering knob is refused when asked for by name and skipped
    /// (the study notes why) when it comes with every knob.
    pub fn orderings(
        _: &str,
        _: &str,
        _: Option<&std::path::Path>,
        explicit: bool,
    ) -> Result<Option<std::sync::Arc<dyn model_runtime::study::Orderings>>, Failure> {
        if explicit {
            return Err(Failure(
                "error: --knobs ordering rebuilds the spec through the engine's interpreter, \
                 and this flexarm was built without it; build with \
                 `cargo run --release --features preview -- study SCENE --knobs ordering`"
                    .to_string(),
            ));
        }
        Ok(None)
    }

    pub fn modes(_: &str, _: &str, _: Basis, _: bool) -> Result<(), Failure> {
        run(None, "", &RunOptions::default(), None)
    }

    pub fn run(_: Option<&str>, _: &str, _: &RunOptions, _: Option<f64>) -> Result<(), Failure> {
        Err(Failure(
            "error: --spec runs a spec through the interpreter, and this flexarm was built without it; \
             build with `cargo run --release --features preview -- run SCENE --spec FILE`"
                .to_string(),
        ))
    }
}
