"""examples/plugins: a plug-in package installed in the environment is nameable in TOML, validated like a
built-in, recorded in the store, found by the Dask workers, and its comparison sweep runs (2 seeds)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from netswarm.experiments.export import dataframe

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "plugins"


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The example package installed (offline, no dependencies: netswarm is already here) into a
    directory of its own, built from a copy so that the build leaves nothing in the repository."""
    work = tmp_path_factory.mktemp("plugins")
    src = work / "src"
    shutil.copytree(EXAMPLE, src, ignore=shutil.ignore_patterns("__pycache__", "build", "*.egg-info"))
    target = work / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
                    "--no-build-isolation", "--target", str(target), str(src)], check=True)
    return target


def _netswarm(site: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)])}
    return subprocess.run([sys.executable, "-m", "netswarm", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=900)


def test_an_installed_plugins_parameters_get_the_one_line_errors(site: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n[motion.controller]\nkind = "olfati_saber"\nepsilon = -1.0\n',
                   encoding="utf-8")
    res = _netswarm(site, "check", str(bad), cwd=tmp_path)
    assert res.returncode == 2
    assert res.stderr == ("netswarm: error: motion.controller.olfati_saber.epsilon: Input should be greater "
                          "than 0\n")
    good = tmp_path / "good.toml"
    good.write_text('name = "good"\n[motion.controller]\nkind = "olfati_saber"\n'
                    '[[radio.loss]]\nkind = "log_normal_shadowing"\n', encoding="utf-8")
    assert _netswarm(site, "check", str(good), cwd=tmp_path).returncode == 0


def test_the_comparison_sweep_runs_on_workers_that_find_the_plugins(site: Path, tmp_path: Path) -> None:
    text = (EXAMPLE / "sweeps" / "flocking_vs_paper.toml").read_text(encoding="utf-8")
    base = ROOT / "scenarios" / "paper" / "fig4_sine_leaderless.toml"
    text = re.sub(r'^base = ".*"$', f'base = "{base}"', text, flags=re.M)
    text = re.sub(r"^seeds = \d+$", "seeds = 2", text, flags=re.M)
    sweep = tmp_path / "flocking_vs_paper.toml"
    sweep.write_text(text, encoding="utf-8")
    store = tmp_path / "f.sqlite"
    res = _netswarm(site, "sweep", str(sweep), "--store", str(store), "--workers", "1", "--quiet",
                    cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    frame = dataframe(store)
    assert len(frame) == 2 * 3 * 2 and set(frame["status"]) == {"finished"}
    # The workers ran the plug-ins, and the rows say which plug-in version they came from.
    assert all("; plugins netswarm-example-plugins 0.1.0" in c for c in frame["code"])
    assert frame["swarm_radius_mean_m"].notna().all() and frame["polarisation_mean"].notna().all()
    # The override as the schema normalised it: the plug-in's defaults spelled out, so they are in the key.
    frame["controller"] = [json.loads(c)["kind"] for c in frame["param.motion.controller"]]
    assert json.loads(frame["param.motion.controller"][frame["controller"] == "olfati_saber"].iloc[0]) == {
        "kind": "olfati_saber", "a": 5.0, "b": 5.0, "c_alpha1": 1.0, "c_alpha2": 4.0, "c_gamma1": 0.5,
        "c_gamma2": 2.0 ** 0.5, "d_m": None, "epsilon": 0.1, "h": 0.2, "r_m": None, "speed_mps": 15.0,
        "stop_factor": 1.2, "time_unit_s": 10.0}
    by = frame.groupby("controller")["travel_time_s"].mean()
    assert sorted(by.index) == ["olfati_saber", "paper"] and by["olfati_saber"] != by["paper"]
    # Parquet export of the comparison, as the sweep file's header says.
    out = tmp_path / "f.parquet"
    res = _netswarm(site, "sweep", str(sweep), "--store", str(store), "--export", str(out), cwd=tmp_path)
    assert res.returncode == 0 and out.is_file()
