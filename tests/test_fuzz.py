"""The test that keeps every bad input a clean error (issue #15): hypothesis-generated scenario files and
sweep files — type confusions, extremes, NaN and infinity, missing and unknown keys, odd unicode — through
the real command line. Every case either validates and runs within a small budget (exit 0) or exits 2
with exactly one ``netswarm: error:`` line on stderr; never a traceback, and a refused case leaves no file.

Bounded for the suite (``NETSWARM_FUZZ_EXAMPLES``, default 12 per test; runs are kept tiny by lowering the
resource limits of :mod:`netswarm.budget`); ``make fuzz`` runs a longer campaign.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from netswarm.cli import main

EXAMPLES = int(os.environ.get("NETSWARM_FUZZ_EXAMPLES", "12"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=EXAMPLES <= 50,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

BASE: dict[str, Any] = {"name": "fz", "seed": 1, "swarm": {"n_robots": 3}, "path": {"length_m": 600.0},
                        "run": {"max_time_s": 60.0, "init_max_s": 20.0}}

# Values that break things: wrong types, extremes, NaN/inf, odd unicode, containers where scalars belong.
_ODD_TEXT = st.text(alphabet=st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=6)
_SCALARS = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    _ODD_TEXT,
    st.sampled_from([0, -1, 1, 2**63, 2**64, 1e-300, 1e300, -0.0, "", "5", "nan", "\u202e", "\U0001f916",
                     "none", "bernoulli", "line", "hierarchical"]),
)
_NASTY = st.one_of(_SCALARS, st.lists(_SCALARS, max_size=3),
                   st.dictionaries(st.sampled_from(["kind", "p", "x", "delay_s", "centre"]), _SCALARS,
                                   max_size=2))

# Sensible values per field, so that some cases validate and run.
_SENSIBLE: dict[str, list[Any]] = {
    "seed": [0, 7], "profile": ["original", "fidelity"], "description": ["é ü \u4e2d"],
    "swarm.n_robots": [1, 2, 4], "swarm.dimensions": [2, 3], "swarm.deployment": ["lattice", "random"],
    "swarm.deploy_spacing_m": [100.0, 250.0],
    "path.kind": ["sine", "circle", "line"], "path.length_m": [400.0, 1000.0], "path.amplitude_m": [50.0],
    "path.waypoint_spacing_m": [50.0, 300.0], "path.arc_deg": [90.0, 360.0],
    "radio.channel": ["ideal", "hello"], "radio.range_m": [280.0, 400.0], "radio.hello_period_s": [0.5, 2.0],
    "radio.loss": [[{"kind": "bernoulli", "p": 0.3}], [{"kind": "gilbert_elliott"}]],
    "radio.latency": [{"kind": "uniform", "low_s": 0.0, "high_s": 0.3}, {"kind": "constant", "delay_s": 5.0}],
    "motion.control_period_s": [0.25, 1.0], "motion.v_max_mps": [10.0, 40.0],
    "leader.strategy": ["hierarchical", "egalitarian"],
    "obstacles.shapes": [[{"kind": "sphere", "centre": [300.0, 0.0, 0.0], "radius_m": 50.0}]],
    "faults.failures": [[{"at_s": 5.0, "count": 1}]],
    "faults.gps": [{"kind": "gaussian", "sigma_m": 3.0}],
    "run.max_time_s": [10.0, 30.0], "run.init_max_s": [5.0], "run.init_min_s": [0.0, 4.0],
}
_FIELDS = [*sorted(_SENSIBLE), "name", "radio.hello_jitter_s", "radio.neighbour_timeout_s",
           "motion.desired_distance_m", "adaptive.ratio_min", "leader.leader_id", "faults.jammed",
           "faults.loss_bursts", "path.source", "path.waypoints", "swarm.bogus", "bogus", "radio.\u00e9",
           "run"]


@st.composite
def scenarios(draw: st.DrawFn) -> dict[str, Any]:
    data = json.loads(json.dumps(BASE))
    for _ in range(draw(st.integers(min_value=1, max_value=4))):
        dotted = draw(st.sampled_from(_FIELDS))
        *parents, leaf = dotted.split(".")
        node = data
        for key in parents:
            node = node.setdefault(key, {})
            if not isinstance(node, dict):
                break
        else:
            if draw(st.integers(0, 9)) == 0:
                node.pop(leaf, None)  # a missing key
            else:
                sensible = _SENSIBLE.get(dotted)
                node[leaf] = draw(st.sampled_from(sensible) if sensible and draw(st.booleans())
                                  else _NASTY)
    return data


@st.composite
def sweeps(draw: st.DrawFn) -> dict[str, Any]:
    data: dict[str, Any] = {"name": draw(st.sampled_from(["sw", "s w", "", "\u00e9"])), "base": "s.toml"}
    if draw(st.booleans()):
        data["seeds"] = draw(st.one_of(st.integers(min_value=-5, max_value=2**70), _NASTY,
                                       st.lists(st.integers(min_value=-1, max_value=2**65), max_size=3)))
    else:
        data["seeds"] = draw(st.sampled_from([1, 2, [3, 9]]))
    grid: dict[str, Any] = {}
    for _ in range(draw(st.integers(min_value=0, max_value=2))):
        dotted = draw(st.sampled_from([*_FIELDS, "seed", "swarm"]))
        sensible = _SENSIBLE.get(dotted)
        values = (draw(st.lists(st.sampled_from(sensible), min_size=1, max_size=2, unique_by=repr))
                  if sensible and draw(st.booleans()) else draw(st.one_of(st.lists(_NASTY, max_size=2),
                                                                          _NASTY)))
        grid[dotted] = values
    if grid:
        data["grid"] = grid
    return data


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{ " + ", ".join(f"{json.dumps(k, ensure_ascii=False)} = {_toml_value(x)}" for k, x in v.items()) \
        + " }"


def _toml(data: dict[str, Any]) -> str:
    lines = [f"{json.dumps(k, ensure_ascii=False)} = {_toml_value(v)}" for k, v in data.items()
             if not isinstance(v, dict)]
    for table, body in data.items():
        if isinstance(body, dict):
            lines.append(f"[{json.dumps(table, ensure_ascii=False)}]")
            lines += [f"{json.dumps(k, ensure_ascii=False)} = {_toml_value(v)}" for k, v in body.items()]
    return "\n".join(lines) + "\n"


@contextlib.contextmanager
def _case_dir() -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix="netswarm-fuzz-") as d:
        yield Path(d)


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _clean(code: int, err: str) -> None:
    assert "Traceback" not in err, err
    if code != 0:
        assert code == 2, (code, err)
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("netswarm: error: "), err


@pytest.fixture
def small_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    # Whatever validates must also be cheap: the limits make anything bigger a one-line refusal.
    monkeypatch.setenv("NETSWARM_MAX_EVENTS", "30000")
    monkeypatch.setenv("NETSWARM_MAX_MEMORY_MIB", "160")


@FUZZ
@given(data=scenarios())
def test_any_scenario_file_runs_or_is_one_clean_line(data: dict[str, Any], small_budget: None,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    with _case_dir() as d:
        f = d / "s.toml"
        f.write_text(_toml(data), encoding="utf-8")
        capsys.readouterr()
        code = main(["check", str(f)])
        _clean(code, capsys.readouterr().err)
        out = d / "out"
        code = main(["run", str(f), "--out", str(out), "--quiet"])
        _clean(code, capsys.readouterr().err)
        files = _files(d)
        if code == 0:
            assert {x for x in files if x.startswith("out/")} and all(x.endswith(".json") for x in files - {
                "s.toml", "out"}), files
        else:
            assert files == {"s.toml"}, files


@FUZZ
@given(data=sweeps())
def test_any_sweep_file_validates_or_is_one_clean_line(data: dict[str, Any], small_budget: None,
                                                       capsys: pytest.CaptureFixture[str],
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    from netswarm.experiments import command
    from netswarm.experiments.runner import SweepReport

    ran: list[int] = []

    def fake_execute(specs: Any, store: Any, **_: Any) -> SweepReport:
        ran.append(len(specs))  # everything before the cluster is real; the runs themselves are not
        return SweepReport(total=len(specs))

    monkeypatch.setattr(command, "connect", lambda *a, **k: contextlib.nullcontext(None))
    monkeypatch.setattr(command, "execute", fake_execute)
    with _case_dir() as d:
        (d / "s.toml").write_text(_toml(BASE), encoding="utf-8")
        f = d / "sw.toml"
        f.write_text(_toml(data), encoding="utf-8")
        before = _files(d)
        capsys.readouterr()
        code = main(["sweep", str(f), "--store", str(d / "st.sqlite"), "--quiet"])
        _clean(code, capsys.readouterr().err)
        if code == 0:
            assert ran and (d / "st.sqlite").is_file()
        else:
            assert _files(d) == before
