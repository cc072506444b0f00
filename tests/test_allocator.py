"""netswarm.allocator: a run pads glibc's heap once per process, can be told not to, and the pad changes
no result."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from netswarm import allocator

ROOT = Path(__file__).resolve().parents[1]

# A short run in a fresh process: whether the pad is set, and every metric of the run (as its repr, in
# which NaN equals NaN).
_RUN = ("import json; from netswarm.config import parse_scenario; from netswarm.sim import run; "
        "from netswarm import allocator; from dataclasses import asdict; "
        "sc = parse_scenario({'name': 'pad', 'swarm': {'n_robots': 12}, "
        "'radio': {'loss': [{'kind': 'bernoulli', 'p': 0.2}]}, 'run': {'max_time_s': 60.0}}); "
        "m = run(sc, 3).metrics; "
        "print(json.dumps([allocator.pad_heap(), repr(asdict(m))]))")


def _run_in_fresh_process(heap_pad: str | None) -> list[object]:
    env = {k: v for k, v in os.environ.items() if k != "NETSWARM_HEAP_PAD"}
    if heap_pad is not None:
        env["NETSWARM_HEAP_PAD"] = heap_pad
    out = subprocess.run([sys.executable, "-c", _RUN], capture_output=True, text=True, cwd=ROOT, env=env)
    assert out.returncode == 0, out.stderr
    result: list[object] = json.loads(out.stdout)
    return result


def test_the_pad_is_set_once_and_every_later_call_gives_the_first_answer() -> None:
    first = allocator.pad_heap()
    assert allocator.pad_heap() is first
    assert allocator.pad_heap(1) is first
    # This project's machines run glibc (Debian): there the pad is set.
    if allocator._is_glibc():
        assert first is True


def test_netswarm_heap_pad_0_leaves_the_allocator_alone_and_the_run_is_the_same() -> None:
    padded, unpadded = _run_in_fresh_process(None), _run_in_fresh_process("0")
    assert padded[0] is True and unpadded[0] is False
    assert padded[1:] == unpadded[1:]
