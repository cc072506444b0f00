"""netswarm.compiled: the C twins are built and used, guard their arguments, and whole runs are the same
on either path."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from netswarm import compiled
from netswarm.config import load_scenario
from netswarm.control import kernels
from netswarm.metrics import sets
from netswarm.protocol import table_kernels
from netswarm.radio import batch, packets, pairs
from netswarm.sim import RunResult, run
from tests.twins import twins

ROOT = Path(__file__).resolve().parents[1]
_TWIN_MODULES = (kernels, sets, table_kernels, batch, packets, pairs)


def test_every_twin_is_built_and_on_by_default() -> None:
    """A fresh install builds netswarm._kernels, and every run takes its twins: a missing build would
    only show as a slower run, so the suite makes it a failure."""
    assert compiled.ENABLED
    from netswarm import _kernels
    names = {name for name in dir(_kernels) if not name.startswith("_")}
    twins_made = {t.name for m in _TWIN_MODULES for t in vars(m).values() if isinstance(t, compiled.Twin)}
    assert twins_made == names and len(names) == 16


def test_a_module_that_was_not_built_leaves_every_call_on_numpy_with_one_warning() -> None:
    """Where the extension is missing (no C compiler at install), netswarm still runs, on its references,
    and says so once."""
    code = ("import sys, warnings; sys.modules['netswarm._kernels'] = None; "
            "warnings.simplefilter('always'); import netswarm.compiled as c; "
            "from netswarm.metrics import sets; import numpy as np; "
            "print(c.ENABLED, sets.count_present(np.arange(0, 40, 2), np.arange(10)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "5"]
    assert out.stderr.count("compiled twins are not built") == 1


def test_a_bad_argument_to_a_twin_raises_instead_of_reading_outside_an_array() -> None:
    from netswarm import _kernels
    with pytest.raises(IndexError, match="owner"):
        _kernels.sum_by_owner(np.array([0, 5]), np.ones((2, 3)), 3)
    with pytest.raises(TypeError, match="owner"):
        _kernels.sum_by_owner(np.array([0.5, 1.0]), np.ones((2, 3)), 3)
    with pytest.raises(ValueError, match="vectors"):
        _kernels.sum_by_owner(np.array([0, 1]), np.ones((2, 2)), 3)
    with pytest.raises(IndexError, match="counts"):
        _kernels.expand_arrivals(np.zeros((1, 4)), np.array([3]), np.arange(2), 4, np.array([0, 1]), 1, 8)
    with pytest.raises(ValueError, match=r"n_robots: must be a size \(>= 0\)"):
        _kernels.sum_by_owner(np.array([0]), np.ones((1, 3)), -1)
    with pytest.raises(TypeError, match="desired_m: must be a number"):
        _kernels.edge_forces(np.ones((1, 3)), np.ones(1), "far", 1.0, 1.0, True, 1.0)
    with pytest.raises(TypeError, match="sum_by_owner: takes 3 arguments, got 2"):
        _kernels.sum_by_owner(np.array([0]), np.ones((1, 3)))


def test_a_twin_writes_through_to_an_array_that_is_not_contiguous() -> None:
    """store_rows writes into the tables' stores in place; a strided store gets the writes too."""
    from netswarm.protocol import table_kernels as tk
    rng = np.random.default_rng(3)
    fields, int_fields = rng.random((4, 6)), rng.integers(0, 9, (4, 2))
    stores = [np.zeros((10, 3))[:, :2], np.zeros((10, 4), dtype=np.int64)[:, ::2], np.zeros(10)]
    expected = [a.copy() for a in stores]
    args = (np.array([7, 2]), np.array([3, 0]), fields, int_fields, rng.random(4), np.array([5, 1]))
    tk.store_rows_numpy(*expected, *args)
    with twins(True):
        tk.store_rows(*stores, *args)
    assert all(np.array_equal(a, b) for a, b in zip(stores, expected, strict=True))


def test_numpy_kernels_setting_turns_every_twin_off_and_a_bad_one_is_refused_with_status_2() -> None:
    code = "import netswarm.compiled as c; print(c.ENABLED)"
    env = {**os.environ, "NETSWARM_KERNELS": "numpy"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0 and out.stdout.strip() == "False"
    env["NETSWARM_KERNELS"] = "cuda"
    bad = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == ["NETSWARM_KERNELS: must be 'compiled' or 'numpy', got 'cuda'"]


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
    with every call on its compiled twin, the same metrics, the same
    protocol events and the same final positions as the numpy reference."""
    sc = load_scenario(ROOT / "scenarios" / scenario).with_overrides(overrides)
    with twins(True):
        fast = run(sc, 4)
    with twins(False):
        reference = run(sc, 4)
    assert _same_run(fast, reference)
