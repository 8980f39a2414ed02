"""flexarm.run against the CLI: the same scene, run by the `flexarm` binary in another
process, gives the CSV whose every column the arrays must equal, bit for bit."""

import csv
import json
import threading
import time
import warnings

import numpy as np
import pytest

import flexarm
from conftest import run_cli

DEFAULT = (
    "model = \"flexible_arm\"\nmodes = { v = 4, w = 4 }\nduration = 1.5\n\n"
    "[prescribed]\nd = \"fixed\"\n\n"
    "[inputs]\nT = { kind = \"bang-bang\", amplitude = 0.5, t_start = 0.0, t_switch = 0.5, t_end = 1.0 }\n\n"
    "[output]\ndir = \"cli\"\nevery = 0.005\nplots = false\n"
)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return header, {name: np.array([float(r[k]) for r in body]) for k, name in enumerate(header)}


def test_arrays_equal_the_cli_csv(tmp_path, cli, scene_file, root):
    path = scene_file(DEFAULT)
    run_cli(cli, "run", str(path), "--no-progress", cwd=tmp_path)
    header, want = read_csv(tmp_path / "cli" / "timeseries.csv")
    summary = json.loads((tmp_path / "cli" / "summary.json").read_text())

    result = flexarm.run(flexarm.Scene.load(path))
    assert result.status == "completed"
    assert result.names == header
    assert len(result.t) == len(want["t"]) > 100
    for name in header:
        # The CSV's text is the shortest that parses back to the exact double.
        np.testing.assert_array_equal(result[name], want[name], err_msg=name)
    for key in ("max_abs_v_tip", "max_abs_w_tip", "energy_balance_error", "steps", "samples"):
        assert result.summary[key] == summary[key], key
    assert result.validity["max_deflection_ratio"] == summary["validity"]["max_deflection_ratio"]
    df = result.to_pandas()
    assert list(df.columns) == header[1:]
    np.testing.assert_array_equal(df.index.to_numpy(), want["t"])


def test_a_dict_scene_and_overrides_run_as_their_file(tmp_path, cli, scene_file):
    """Scene(dict).with_parameters(...) against the CLI on a file with the same values."""
    as_dict = {
        "model": "flexible_arm",
        "modes": {"v": 2, "w": 2},
        "prescribed": {"d": "fixed"},
        # A top-level key after a table: written before the tables (TOML's trap).
        "duration": 0.5,
        "inputs": {"T": {"kind": "step", "amplitude": 0.2, "t_step": 0.0}},
        "output": {"every": 0.01},
    }
    scene = flexarm.Scene(as_dict).with_parameters(mC=0.3)
    assert scene.parameters["mC"] == 0.3
    path = scene_file(
        "model = \"flexible_arm\"\nmodes = { v = 2, w = 2 }\nduration = 0.5\n"
        "[parameters]\nmC = 0.3\n[prescribed]\nd = \"fixed\"\n"
        "[inputs]\nT = { kind = \"step\", amplitude = 0.2, t_step = 0.0 }\n"
        "[output]\ndir = \"cli\"\nevery = 0.01\nplots = false\n"
    )
    run_cli(cli, "run", str(path), "--no-progress", cwd=tmp_path)
    header, want = read_csv(tmp_path / "cli" / "timeseries.csv")
    result = flexarm.run(scene)
    for name in header:
        np.testing.assert_array_equal(result[name], want[name], err_msg=name)


def test_out_keeps_the_cli_files(tmp_path):
    scene = flexarm.Scene.from_toml(DEFAULT, "default.toml")
    result = flexarm.run(scene, out=tmp_path / "kept")
    header, want = read_csv(tmp_path / "kept" / "timeseries.csv")
    assert (tmp_path / "kept" / "summary.json").is_file()
    np.testing.assert_array_equal(result["v_tip"], want["v_tip"])


def test_warnings_are_python_warnings(tmp_path, cli, scene_file):
    """A bound the run crosses: the CLI's summary lists the warning, Python warns it."""
    text = DEFAULT + "\n[validity]\nmax_energy_balance_error = 1e-12\n"
    path = scene_file(text)
    run_cli(cli, "run", str(path), "--no-progress", cwd=tmp_path)
    cli_warnings = json.loads((tmp_path / "cli" / "summary.json").read_text())["warnings"]
    assert cli_warnings
    with pytest.warns(flexarm.ValidityWarning) as caught:
        result = flexarm.run(path.as_posix())
    assert [str(w.message) for w in caught] == cli_warnings
    assert result.warnings == cli_warnings


def test_the_gil_is_released_while_running():
    """A Python thread keeps counting while a run integrates."""
    scene = flexarm.Scene.from_toml(DEFAULT.replace("duration = 1.5", "duration = 300.0"), "long.toml")
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.005)

    th = threading.Thread(target=count)
    th.start()
    start = time.perf_counter()
    flexarm.run(scene, warn=False)
    end = time.perf_counter()
    stop.set()
    th.join()
    during = [t for t in ticks if start < t < end]
    # At least one tick per 50 ms of the run: the thread was never held off for long.
    assert end - start > 0.1
    assert len(during) >= (end - start) / 0.05, (len(during), end - start)


def test_models_lists_the_catalogue(cli, tmp_path):
    listing = run_cli(cli, "models", cwd=tmp_path).stdout
    for m in flexarm.models():
        assert f"{m['name']} (specs/{m['spec']})" in listing
        if m["compiled"]:
            for p in m["parameters"]:
                assert p["doc"] in listing
    arm = next(m for m in flexarm.models() if m["name"] == "flexible_arm")
    assert {"v": 4, "w": 4} in arm["variants"]
    assert "T" in arm["inputs"] and "gravity" in [e["name"] for e in arm["effects"]]
