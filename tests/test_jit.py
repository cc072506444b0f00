"""netswarm.jit: when a call takes its compiled twin, and whole runs that are the same on either path."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from netswarm import jit
from netswarm.config import load_scenario
from netswarm.sim import RunResult, run
from tests.twins import twins

ROOT = Path(__file__).resolve().parents[1]


def test_a_call_takes_its_twin_from_the_size_threshold_in_long_runs_or_once_numba_is_loaded_if_enabled(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(jit, "ENABLED", True)
    monkeypatch.setattr(jit, "_loaded", False)
    jit.expect_work(jit.MIN_WORK)
    assert not jit.Twin.use(jit.MIN_SIZE - 1)
    assert jit.Twin.use(jit.MIN_SIZE)
    jit.expect_work(jit.MIN_WORK - 1)  # a short run: not worth loading numba for
    assert not jit.Twin.use(10 * jit.MIN_SIZE)
    monkeypatch.setattr(jit, "_loaded", True)  # loaded already: any run takes its twins
    assert jit.Twin.use(jit.MIN_SIZE_LOADED) and not jit.Twin.use(jit.MIN_SIZE_LOADED - 1)
    monkeypatch.setattr(jit, "ENABLED", False)
    assert not jit.Twin.use(10 * jit.MIN_SIZE)
    jit.expect_work(jit.MIN_WORK)


def test_a_numba_that_cannot_be_imported_falls_back_to_numpy_with_the_same_answer(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import builtins

    from netswarm.metrics import sets

    real_import = builtins.__import__

    def no_numba(name: str, *args: object, **kwargs: object) -> object:
        if name == "numba":
            raise ImportError("numba built for another numpy")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_numba)
    monkeypatch.setattr(jit, "ENABLED", True)
    twin = jit.Twin(sets._count_present_loop)
    keys = np.arange(0, 40, 2)
    with pytest.warns(RuntimeWarning, match="numba cannot be imported"):
        assert twin(keys, np.arange(10)) == sets.count_present_numpy(keys, np.arange(10)) == 5
    assert not jit.ENABLED and not jit.Twin.use(10 * jit.MIN_SIZE)


@pytest.mark.parametrize(("n", "max_time_s", "loads"), [(30, 60.0, False), (1000, 20.0, False),
                                                       (1000, 300.0, True)])
def test_only_runs_large_and_long_enough_load_numba(n: int, max_time_s: float, loads: bool) -> None:
    """A paper-scale run (N = 30) and a short large one (N = 1000 for 20 s, 40,000 robot-rounds) stay on
    the numpy reference: numba's start would cost them more than their twins save. A long large one
    (600,000 robot-rounds) loads it."""
    # The first 20 s of each: the expected work is the scenario's (robots x rounds up to max_time_s).
    code = ("import sys; from netswarm.config import parse_scenario; from netswarm import Simulation; "
            f"Simulation(parse_scenario({{'swarm': {{'n_robots': {n}, 'deployment': 'lattice'}}, "
            f"'run': {{'max_time_s': {max_time_s}, 'init_min_s': 1.0}}}}), 1).run(until_s=20.0); "
            "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == str(loads)


def test_numpy_kernels_setting_turns_every_twin_off_and_a_bad_one_is_refused_with_status_2() -> None:
    code = "import netswarm.jit as j; print(j.ENABLED)"
    env = {**os.environ, "NETSWARM_KERNELS": "numpy"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0 and out.stdout.strip() == "False"
    env["NETSWARM_KERNELS"] = "cuda"
    bad = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == ["NETSWARM_KERNELS: must be 'numba' or 'numpy', got 'cuda'"]


def _same_run(a: RunResult, b: RunResult) -> bool:
    def same(x: object, y: object) -> bool:
        return x == y or (isinstance(x, float) and isinstance(y, float) and np.isnan(x) and np.isnan(y))

    records = [(a.metrics.as_dict(), b.metrics.as_dict()), (asdict(a.counters), asdict(b.counters))]
    return all(same(x, y) for ra, rb in records for x, y in zip(ra.values(), rb.values(), strict=True)) \
        and np.array_equal(a.final_positions, b.final_positions) \
        and np.array_equal(a.arrival_times_s, b.arrival_times_s, equal_nan=True) \
        and a.events_processed == b.events_processed and repr(a.events) == repr(b.events)


@pytest.mark.parametrize(("scenario", "overrides"), [
    ("paper/fig5_line_leader.toml", {"run.max_time_s": 200.0}),
    ("paper/fig10_obstacle_n10.toml", {"run.max_time_s": 400.0}),
    ("paper/fig9_line_egalitarian_n5.toml", {"run.max_time_s": 200.0}),
    ("examples/lossy_bursty.toml", {"run.max_time_s": 150.0, "faults": {
        "gps": {"kind": "uniform", "max_m": 5.0}, "failures": [{"at_s": 40.0, "count": 2}]}}),
])
def test_every_twin_on_gives_the_numpy_run_bit_for_bit(scenario: str, overrides: dict[str, object]) -> None:
    """Leader and followers, an obstacle walk, the egalitarian hierarchy, bursty loss with random latency,
    GPS errors and failures:
    with every call on its compiled twin (at this size they would not be), the same metrics, the same
    protocol events and the same final positions as the numpy reference."""
    sc = load_scenario(ROOT / "scenarios" / scenario).with_overrides(overrides)
    with twins(True):
        fast = run(sc, 4)
    with twins(False):
        reference = run(sc, 4)
    assert _same_run(fast, reference)
