"""The project's own numbers, from its release binaries: spin-up runs and generation time."""

import csv
import json
import re
import resource
import subprocess
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
FLEXARM = ROOT / "target" / "release" / "flexarm"
MODEL_GEN = ROOT / "target" / "release" / "model-gen"


def scene_variant(scene, modes, solver, out_dir, duration, model=None):
    """The scene's text with its modes, duration, [solver] table and output dir (and, if
    given, its model) replaced, and no plots: Exudyn's timed solve writes no files and
    draws nothing, so the project's run writes its CSV and summary but not its SVGs (half
    of a long run's instructions at one mode, docs/performance.md "Output")."""
    text = (ROOT / scene).read_text()
    if model is not None:
        text, k = re.subn(r'(?m)^model = ".*"$', f'model = "{model}"', text)
        if k != 1:
            raise ValueError(f"{scene}: no single `model = ...` line")
    text, k = re.subn(r"(?m)^duration = .*$", f"duration = {duration!r}", text)
    if k != 1:
        raise ValueError(f"{scene}: no single `duration = ...` line")
    text, k = re.subn(r"(?m)^modes = \{[^}]*\}$", f"modes = {{ v = {modes}, w = {modes} }}", text)
    if k != 1:
        raise ValueError(f"{scene}: no single `modes = {{...}}` line")
    head, sep, tail = text.partition("[solver]")
    if not sep:
        raise ValueError(f"{scene}: no [solver] table")
    rest = tail.split("\n[", 1)
    after = ("\n[" + rest[1]) if len(rest) > 1 else ""
    after = re.sub(r'(?m)^dir = ".*"$', f'dir = "{out_dir}"', after)
    after = re.sub(r"(?m)^plots = .*\n", "", after)
    after, k = re.subn(r"(?m)^\[output\]$", "[output]\nplots = false", after)
    if k != 1:
        raise ValueError(f"{scene}: no single [output] table")
    return head + "[solver]\n" + solver + "\n" + after


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_scene(scene, modes, solver, work, duration=30.0, model=None):
    """One `flexarm run` of a scene variant; returns its summary, the process's (wall, CPU)
    seconds and (t, v_tip)."""
    work.mkdir(parents=True, exist_ok=True)
    tag = re.sub(r"[^A-Za-z0-9]+", "_", f"{Path(scene).stem}_{model or ''}_{modes}_{solver}_{duration}").strip("_")
    out = work / tag
    path = work / f"{tag}.toml"
    path.write_text(scene_variant(scene, modes, solver, out, duration, model))
    t0, c0 = time.perf_counter(), children_cpu()
    p = subprocess.run([str(FLEXARM), "run", str(path), "--no-progress"], cwd=ROOT, capture_output=True, text=True)
    process_s = (time.perf_counter() - t0, children_cpu() - c0)
    if p.returncode != 0:
        raise RuntimeError(f"flexarm run {path} failed:\n{p.stderr}")
    summary = json.loads((out / "summary.json").read_text())
    with open(out / "timeseries.csv") as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    it, iv = head.index("t"), head.index("v_tip")
    data = np.array([[float(r[it]), float(r[iv])] for r in rows[1:]])
    return summary, process_s, data[:, 0], data[:, 1]


def generation_s(modes, spec="specs/flexible_arm.kane"):
    """(wall, CPU) seconds of `model-gen expand SPEC --modes v=N,w=N` (spec text to Rust
    source, process start and printing included), and the generated source's size."""
    t0, c0 = time.perf_counter(), children_cpu()
    p = subprocess.run(
        [str(MODEL_GEN), "expand", spec, "--modes", f"v={modes},w={modes}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    wall = (time.perf_counter() - t0, children_cpu() - c0)
    if p.returncode != 0:
        raise RuntimeError(f"model-gen expand failed:\n{p.stderr}")
    return wall, len(p.stdout)


def compiled_models():
    """{model: [mode counts of its variants]} for the models this flexarm binary has compiled
    (`flexarm models`; a declared model that is not compiled says so on its next line)."""
    p = subprocess.run([str(FLEXARM), "models"], cwd=ROOT, capture_output=True, text=True, check=True)
    out, name = {}, None
    for line in p.stdout.splitlines():
        if line and not line[0].isspace():
            name = line.split()[0]
        elif name and line.strip().startswith("variants:"):
            out[name] = sorted({int(m) for m in re.findall(r"\bv = (\d+)", line)})
    return out


def find(summary, *keys):
    """The first of `keys` present in a (possibly nested) summary."""
    stack = [summary]
    while stack:
        d = stack.pop()
        if isinstance(d, dict):
            for k in keys:
                if k in d and not isinstance(d[k], (dict, list)):
                    return d[k]
            stack.extend(d.values())
    return None
