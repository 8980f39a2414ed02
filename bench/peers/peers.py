"""Peers side by side: Exudyn and SymPy/PyDy against the project, in one run.

Writes OUT/peers.md (the table), OUT/peers.json (every number) and
OUT/exudyn_spinup_<omega>.csv (Exudyn's finest ANCF tip history, which
tests/tests/reference_data.rs holds the project's rod against). Run through ./run.
"""

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import exudyn_spinup as ex
import project
import sympy_arm

HERE = Path(__file__).resolve().parent

# Exudyn's whole ladder (issue 25, item 6): both element families, 2 to 16 elements, fixed
# steps from 2.5 to 20 ms; a setting that fails (Newton does not converge, the step is past
# its stability) is recorded as failed, not dropped. The finest ANCF run (16 elements,
# 1.25 ms, and its step halved) says how far Exudyn itself is from the truth.
EXUDYN_ELEMENTS = ["ancf", "beam2d"]
EXUDYN_COUNTS = [2, 4, 8, 16]
EXUDYN_STEPS_MS = [20.0, 10.0, 5.0, 2.5]
EXUDYN_FINE = [("ancf", 16, 1.25e-3), ("ancf", 16, 0.625e-3)]
# The truth: the project's extensible geometrically exact rod (tests/src/elastica_reference.rs,
# converged to 3e-8 of the peak; scenes/reference/README.md), not any peer's or model's run.
REFERENCE = {10.0: "scenes/reference/spinup.csv", 4.0: "scenes/reference/spinup_4.csv"}
PROJECT_MODES = [1, 2, 4, 6, 8]
# The compiled models the ladder runs: the paper's arm and, when this flexarm has them
# (`--features models/NAME`; `run` builds the foreshortening arm in), the higher-fidelity
# arms. A higher-fidelity arm added to specs/ goes here and into `run`'s features.
PROJECT_MODELS = ["flexible_arm", "flexible_arm_foreshortening"]
# The scene's dopri5 is bound by stability on this problem (about 4,000 steps at any
# rtol), so the implicit methods are in the ladder too.
PROJECT_SOLVERS = [
    ("dopri5 rtol 1e-8", 'method = "dopri5"\nrtol = 1e-8\natol = 1e-10'),
    ("esdirk rtol 1e-4", 'method = "esdirk"\nrtol = 1e-4\natol = 1e-6'),
    ("esdirk rtol 1e-6", 'method = "esdirk"\nrtol = 1e-6\natol = 1e-8'),
    ("gen.-α h = 0.01 s", 'method = "generalized-alpha"\ndt = 0.01\nrho_inf = 0.9'),
    ("gen.-α h = 5 ms", 'method = "generalized-alpha"\ndt = 0.005\nrho_inf = 0.9'),
]
SYMPY_MODES = [2, 4, 6]
LEVELS = [1e-2, 1e-3, 1e-4]
REPEATS = 5


def errors(t, v, t_ref, v_ref):
    """Max and RMS over the whole history of |v - v_ref|, relative to max |v_ref|."""
    vi = np.interp(t_ref, t, v)
    peak = float(np.max(np.abs(v_ref)))
    d = vi - v_ref
    return float(np.max(np.abs(d)) / peak), float(np.sqrt(np.mean(d * d)) / peak)


def median_spread(xs):
    return float(statistics.median(xs)), float(min(xs)), float(max(xs))


def uptime():
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "uptime unavailable"


def read_reference(omega, duration):
    """The truth's (t, v_tip) up to `duration`, read from scenes/reference/."""
    data = np.loadtxt(project.ROOT / REFERENCE[omega], delimiter=",", skiprows=1)
    keep = data[:, 0] <= duration + 1e-9
    return data[keep, 0], data[keep, 1]


def exudyn_ladder(quick):
    if quick:
        return [("ancf", 4, 10e-3), ("beam2d", 4, 10e-3)]
    return [(el, n, h * 1e-3) for el in EXUDYN_ELEMENTS for n in EXUDYN_COUNTS for h in EXUDYN_STEPS_MS]


def exudyn_one(el, n, h, omega, duration, t_ref, v_ref):
    steps = int(round(duration / h))
    row = {"element": el, "elements": n, "steps": steps, "h": duration / steps, "wall_s": [], "cpu_s": []}
    try:
        (w, c), s, d, t, v = ex.run(el, n, steps, omega, duration=duration)
    except RuntimeError as e:
        row.update({"failed": str(e), "err_max": float("inf"), "err_rms": float("inf")})
        return row, None
    emax, erms = errors(t, v, t_ref, v_ref)
    row.update({"dofs": d, "wall_s": [w], "cpu_s": [c], "setup_s": s, "err_max": emax, "err_rms": erms, "peak": float(np.max(np.abs(v)))})
    return row, (t, v)


def exudyn_study(omega, duration, quick, t_ref, v_ref):
    runs = [exudyn_one(el, n, h, omega, duration, t_ref, v_ref)[0] for el, n, h in exudyn_ladder(quick)]
    # Exudyn's own convergence: its finest ANCF runs against the truth and against each other.
    fine = []
    hists = []
    for el, n, h in EXUDYN_FINE if not quick else [("ancf", 8, 5e-3), ("ancf", 8, 2.5e-3)]:
        row, hist = exudyn_one(el, n, h, omega, duration, t_ref, v_ref)
        fine.append(row)
        hists.append(hist)
    conv = None
    if all(h is not None for h in hists):
        conv, _ = errors(hists[0][0], hists[0][1], hists[1][0], hists[1][1])
    peak = float(np.max(np.abs(v_ref)))
    ref = {"file": REFERENCE[omega], "peak": peak, "t_peak": float(t_ref[np.argmax(np.abs(v_ref))]), "exudyn_fine": fine, "exudyn_step_halving": conv}
    return ref, runs, hists[0]


def project_study(scene, t_ref, v_ref, work, duration, quick, models):
    """Every model, mode count and solver once (the matched picks are retimed in pairs)."""
    runs = []
    modes = PROJECT_MODES if not quick else [2, 4]
    solvers = PROJECT_SOLVERS if not quick else PROJECT_SOLVERS[:2]
    # The project's own converged solution: the paper's arm, the most modes, a tight tolerance.
    tight = 'method = "dopri5"\nrtol = 1e-11\natol = 1e-13'
    _, _, t_self, v_self = project.run_scene(scene, max(modes), tight, work, duration)
    for model, compiled in models.items():
        for n in [m for m in modes if m in compiled] or compiled[-1:]:
            for label, solver in solvers:
                try:
                    summary, (proc_s, cpu_s), t, v = project.run_scene(scene, n, solver, work, duration, model)
                except RuntimeError as e:
                    runs.append({"model": model, "modes": n, "solver": label, "failed": (str(e).strip().splitlines() or [""])[-1], "err_max": float("inf"), "err_self": float("inf"), "cpu_s": [], "wall_s": []})
                    continue
                walls, procs, cpus = [float(project.find(summary, "wall_s"))], [proc_s], [cpu_s]
                emax, erms = errors(t, v, t_ref, v_ref)
                smax, _ = errors(t, v, t_self, v_self)
                runs.append(
                    {
                        "model": model,
                        "scene": scene,
                        "modes": n,
                        "solver": label,
                        "solver_toml": solver,
                        "wall_s": walls,
                        "process_s": procs,
                        "cpu_s": cpus,
                        "integration_wall_s": project.find(summary, "integration_wall_s"),
                        "steps": project.find(summary, "steps"),
                        "rhs_evals": project.find(summary, "rhs_evals"),
                        "err_max": emax,
                        "err_rms": erms,
                        "err_self": smax,
                        "peak": float(np.max(np.abs(v))),
                    }
                )
    return runs


def sympy_study(work, omegas, refs, duration, quick):
    out = []
    for n in SYMPY_MODES if not quick else [2]:
        model = sympy_arm.derive(n)
        fn, gen_s, compile_s = sympy_arm.generate(model, str(work / f"pydy_{n}"))
        ev = sympy_arm.Evaluator(model, fn, [1.2, 14000.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        eval_s, rhs_s = sympy_arm.rhs_cost(ev, 2000 if quick else 20000)
        row = {
            "modes": n,
            "coordinates": len(model["q"]),
            "modal_integrals": model["integrals"],
            "ops": sympy_arm.count_ops(model),
            "derive_s": model["derive_s"],
            "derive_cpu_s": model["derive_cpu_s"],
            "codegen_s": gen_s[0],
            "codegen_cpu_s": gen_s[1],
            "compile_s": compile_s[0],
            "compile_cpu_s": compile_s[1],
            "eval_us": eval_s * 1e6,
            "rhs_us": rhs_s * 1e6,
            "spinup": {},
        }
        for omega in omegas:
            (wall, cpu), nfev, t, v = sympy_arm.spinup(model, ev, omega, duration=duration)
            emax, erms = errors(t, v, *refs[omega])
            row["spinup"][str(omega)] = {"wall_s": wall, "cpu_s": cpu, "rhs_evals": nfev, "err_max": emax, "err_rms": erms, "peak": float(np.max(np.abs(v)))}
        out.append(row)
    return out


def cheapest(runs, level, key="err_max"):
    ok = [r for r in runs if r[key] <= level and r["cpu_s"]]
    return min(ok, key=lambda r: statistics.median(r["cpu_s"])) if ok else None


def exudyn_fresh(e, omega, duration):
    """One Exudyn solve in a fresh Python process (exudyn_spinup.py's command line), as
    the project's run is a fresh process: (wall, CPU) seconds of `SolveDynamic`."""
    cmd = [sys.executable, str(HERE / "exudyn_spinup.py"), e["element"], str(e["elements"]), str(e["steps"]), str(omega), str(duration)]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    wall, cpu = json.loads(out.strip().splitlines()[-1])
    return wall, cpu


def retime_pair(e, p, omega, duration, work):
    """Time the two picks of one level in alternating runs, Exudyn then the project, REPEATS
    pairs (bench/cold-pairs' way: a change of load falls on both). The ladder's single
    timings that picked them are kept apart, as `ladder_cpu_s`."""
    timed = {}
    for k in range(REPEATS):
        if e is not None:
            w, c = exudyn_fresh(e, omega, duration)
            timed.setdefault("e", []).append((w, c))
        if p is not None:
            _, (w, c), _, _ = project.run_scene(p["scene"], p["modes"], p["solver_toml"], work, duration, p["model"])
            timed.setdefault("p", []).append((w, c))
    out = {}
    for key, run in (("e", e), ("p", p)):
        if run is not None:
            out[key] = {"wall_s": [w for w, _ in timed[key]], "cpu_s": [c for _, c in timed[key]], "ladder_cpu_s": run["cpu_s"]}
    return out


def fmt_t(xs):
    m, lo, hi = median_spread(xs)
    if len(xs) == 1:
        return f"{m:.3g}"
    return f"{m:.3g} ({lo:.3g}–{hi:.3g})"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--quick", action="store_true", help="plumbing check: 3 s, coarse settings")
    ap.add_argument("--render", action="store_true", help="only rewrite peers.md from peers.json")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.render:
        res = json.loads((out / "peers.json").read_text())
        (out / "peers.md").write_text(markdown(res, [10.0, 4.0]))
        print((out / "peers.md").read_text())
        return
    duration = 3.0 if args.quick else ex.DURATION
    omegas = [10.0, 4.0]
    scenes = {10.0: "scenes/spinup.toml", 4.0: "scenes/spinup_4.toml"}
    result = {
        "machine": {"uptime_start": uptime(), "cores": os.cpu_count(), "python": platform.python_version()},
        "versions": {},
        "quick": args.quick,
    }
    import exudyn, sympy, pydy, Cython, scipy

    result["versions"] = {
        "exudyn": exudyn.config.Version() if hasattr(exudyn.config, "Version") else exudyn.__version__,
        "sympy": sympy.__version__,
        "pydy": pydy.__version__,
        "cython": Cython.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }
    refs = {}
    result["spinup"] = {}
    have = project.compiled_models()
    models = {m: have[m] for m in PROJECT_MODELS if m in have}
    result["project_models"] = {"asked": PROJECT_MODELS, "compiled": list(models)}
    for omega in omegas:
        t0 = time.perf_counter()
        t_ref, v_ref = read_reference(omega, duration)
        refs[omega] = (t_ref, v_ref)
        ref, runs, fine = exudyn_study(omega, duration, args.quick, t_ref, v_ref)
        if fine is not None:
            np.savetxt(
                out / f"exudyn_spinup_{omega:g}.csv",
                np.column_stack(fine),
                delimiter=",",
                header="t,v_tip",
                comments="",
                fmt="%.6f,%.10e",
            )
        proj = project_study(scenes[omega], t_ref, v_ref, out / "runs", duration, args.quick, models)
        result["spinup"][str(omega)] = {"reference": ref, "exudyn": runs, "project": proj}
        print(f"spin-up {omega:g}: {time.perf_counter() - t0:.0f} s", flush=True)
    result["sympy"] = sympy_study(out, omegas, refs, duration, args.quick)
    gen = {}
    for n in SYMPY_MODES:
        times = [project.generation_s(n)[0] for _ in range(REPEATS)]
        gen[str(n)] = {
            "wall_s": [w for w, _ in times],
            "cpu_s": [c for _, c in times],
            "source_bytes": project.generation_s(n)[1],
        }
    result["project_generation"] = gen

    # Matched accuracy: the cheapest setting of each tool that meets each level against the
    # truth (by the ladder's one timing), then both timed in alternating pairs.
    for omega in omegas:
        s = result["spinup"][str(omega)]
        matched = []
        for level in LEVELS:
            e = cheapest(s["exudyn"], level)
            p = cheapest(s["project"], level)
            pair = retime_pair(e, p, omega, duration, out / "runs")
            matched.append({"level": level, "exudyn": e, "project": p, "pair": pair})
        s["matched"] = matched
    result["machine"]["uptime_end"] = uptime()
    (out / "peers.json").write_text(json.dumps(result, indent=1, default=lambda o: None))
    (out / "peers.md").write_text(markdown(result, omegas))
    print((out / "peers.md").read_text())


def label_ex(r):
    return f"{'ANCF' if r['element'] == 'ancf' else 'Reissner'} {r['elements']} el., h = {r['h']:.2g} s"


def fe(x):
    return "—" if x is None else f"{x:.1e}"


def med(xs):
    return statistics.median(xs) if isinstance(xs, list) else xs


def ratio(a, b):
    """Median (min–max) of the per-pair ratios: on a shared host the CPU a second buys
    drifts by tens of percent over minutes, and each pair's two runs share that drift."""
    if a is None or b is None:
        return "—"
    m, lo, hi = median_spread([x / y for x, y in zip(a, b)])
    return f"{m:.2g}× ({lo:.2g}–{hi:.2g})"


def label_p(r):
    return f"`{r['model']}` N = {r['modes']}, {r['solver']}"


def markdown(res, omegas):
    L = []
    m = res["machine"]
    L.append(
        f"Machine: {m['cores']} cores, shared; load at start `{m['uptime_start']}`, at end `{m['uptime_end']}`. "
        "Times are CPU seconds (user + system of the process and its children), of Exudyn's `SolveDynamic` and of "
        "the project's whole `flexarm run` process. The ladder times each setting once; the matched picks are then "
        f"timed in {REPEATS} alternating pairs (Exudyn, project, Exudyn, ...): median (min–max). A CPU second "
        "taken under load is inflated too (shared caches, frequency): quote figures with the load they were taken at."
    )
    L.append("Versions: " + ", ".join(f"{k} {v}" for k, v in res["versions"].items()) + ".")
    pm = res.get("project_models", {})
    if pm:
        L.append(f"Project models asked: {', '.join(pm['asked'])}; compiled in this flexarm: {', '.join(pm['compiled'])}.")
    L.append("")
    for omega in omegas:
        s = res["spinup"][str(omega)]
        ref = s["reference"]
        L.append(f"#### Spin-up, Ωs = {omega:g} rad/s: error against the extensible geometrically exact rod")
        L.append("")
        fine = "; ".join(
            f"{label_ex(r)}: {'failed' if r.get('failed') else fe(r['err_max'])}" for r in ref["exudyn_fine"]
        )
        L.append(
            f"Truth: `{ref['file']}` (the project's rod, converged to 3e-8 of the peak); peak |v_tip| {ref['peak']:.6f} m "
            f"at {ref['t_peak']:.2f} s. Errors are the max over the whole history, sampled every 0.01 s, relative to "
            f"that peak. Exudyn's finest runs against it: {fine}; those two against each other (Exudyn's own step "
            f"convergence): {fe(ref['exudyn_step_halving'])}."
        )
        L.append("")
        L.append("| tool | setting | max error | RMS error | CPU (s), one run | RHS / steps |")
        L.append("|---|---|--:|--:|--:|--:|")
        for r in s["exudyn"]:
            if r.get("failed"):
                L.append(f"| Exudyn | {label_ex(r)} | failed | | | {r['steps']} steps |")
                continue
            L.append(f"| Exudyn | {label_ex(r)}, {r['dofs']} coordinates | {r['err_max']:.1e} | {r['err_rms']:.1e} | {fmt_t(r['cpu_s'])} | {r['steps']} steps |")
        for r in s["project"]:
            if r.get("failed"):
                L.append(f"| project | {label_p(r)} | failed: {r['failed']} | | | |")
                continue
            L.append(f"| project | {label_p(r)} | {r['err_max']:.1e} | {r['err_rms']:.1e} | {fmt_t(r['cpu_s'])} | {r['rhs_evals']} RHS |")
        for r in res["sympy"]:
            sp = r["spinup"][str(omega)]
            L.append(
                f"| SymPy/PyDy (Cython) | N = {r['modes']}, scipy DOP853 rtol 1e-8 | {sp['err_max']:.1e} | {sp['err_rms']:.1e} | "
                f"{sp['cpu_s']:.3g} | {sp['rhs_evals']} RHS |"
            )
        L.append("")
        L.append("Matched accuracy (cheapest setting of each that meets the level against the truth; alternating pairs):")
        L.append("")
        L.append("| max error ≤ | Exudyn: setting (error), CPU (s) | project: setting (error), CPU (s) | Exudyn / project, CPU, per pair |")
        L.append("|---|---|---|--:|")
        for mt in s["matched"]:
            e, p, pair = mt["exudyn"], mt["project"], mt.get("pair", {})
            es = f"{label_ex(e)} ({e['err_max']:.1e}): {fmt_t(pair['e']['cpu_s'])}" if e else "none in the ladder"
            ps = f"{label_p(p)} ({p['err_max']:.1e}): {fmt_t(pair['p']['cpu_s'])}" if p else "none: every model's own error is larger"
            r = ratio(pair["e"]["cpu_s"], pair["p"]["cpu_s"]) if e and p else "—"
            L.append(f"| {mt['level']:g} | {es} | {ps} | {r} |")
        L.append("")
    L.append("#### Generation: the project's `model-gen expand` against SymPy `KanesMethod` + PyDy Cython")
    L.append("")
    L.append(
        "| N | project: spec → Rust, full model, CPU (s) | SymPy: derive, planar model (s) | PyDy: C code (s) | "
        "Cython + C compile (s) | SymPy derive + code / project | incl. compile | SymPy ops | SymPy M, f (µs) | SymPy RHS with solve (µs) |"
    )
    L.append("|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|")
    for r in res["sympy"]:
        g = res["project_generation"][str(r["modes"])]
        pg = med(g["cpu_s"])
        sy = r["derive_cpu_s"] + r["codegen_cpu_s"]
        L.append(
            f"| {r['modes']} | {fmt_t(g['cpu_s'])} | {r['derive_cpu_s']:.3g} | {r['codegen_cpu_s']:.3g} | {r['compile_cpu_s']:.3g} | "
            f"{sy / pg:.0f}× | {(sy + r['compile_cpu_s']) / pg:.0f}× | {r['ops']} | {r['eval_us']:.3g} | {r['rhs_us']:.3g} |"
        )
    L.append("")
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    main()
