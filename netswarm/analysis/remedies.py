"""The remedies for the paper's leader case, alone and together, against its own rules on the same seeds
(issue #12).

Fig. 9's 100-seed store (``fig9.sqlite``) holds the hierarchical runs under the paper's rules; the
stores of ``scenarios/sweeps/follower_stop.toml``, ``leader_beta.toml`` and ``both_remedies.toml`` hold
the same scenarios and seeds with ``leader.follower_stop = "settled"``, ``leader.leader_beta_min = 1.0``
and both. Each remedy's run is paired with the paper-rule run of the same channel, path, N and seed,
and the table says, per channel and N, how many pairs there are, how many repeat every motion metric
(the remedy never acted), how many runs had every robot arrive under each rule, the worst completion
time, and the mean T with its t-based CI over the runs in which every robot arrived::

    python analysis/leader_remedies.py out/figs > /tmp/remedies.md
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any

from netswarm.analysis.stats import Row, isnan_value, mean_ci, p

__all__ = ["REMEDIES", "table"]

REMEDIES = (("follower_stop", 'follower_stop = "settled"'), ("leader_beta", "leader_beta_min = 1.0"),
            ("both_remedies", 'follower_stop = "settled" and leader_beta_min = 1.0'))
# The motion metrics a run is compared on (identical pairs: the remedy changed nothing).
SAME = ("arrived_fraction", "travel_time_s", "completion_time_s", "travel_distance_m", "member_loss",
        "leader_front_s", "connected_fraction", "sim_time_s")


def _cell(r: Row) -> tuple[str, str, int, int]:
    return (str(p(r, "radio.channel", "hello")), str(p(r, "path.kind", "line")), int(r["n_robots"]),
            int(r["seed"]))


def _undefined(v: Any) -> bool:
    return v is None or isnan_value(v)


def _same(a: Row, b: Row) -> bool:
    """Whether two runs agree on every metric of :data:`SAME` (an undefined one only with another)."""
    def agree(x: Any, y: Any) -> bool:
        return (_undefined(x) and _undefined(y)) or (not _undefined(x) and not _undefined(y) and x == y)

    return all(agree(a.get(k), b.get(k)) for k in SAME)


def _worst(rows: list[Row], key: str) -> str:
    # A run in which somebody never arrived has no completion time: it ran to the time limit.
    vals = [math.inf if _undefined(r.get(key)) else float(r[key]) for r in rows]
    worst = max(vals, default=math.nan)
    return "never" if worst == math.inf else f"{worst:.0f}"


def table(paper: list[Row], remedy: list[Row]) -> str:
    """The remedy's runs against the paper-rule hierarchical runs of the same cell and seed, per channel
    and N (Markdown); remedy runs without a partner are left out."""
    base = {_cell(r): r for r in paper if p(r, "leader.strategy") == "hierarchical"}
    groups: dict[tuple[str, int], list[tuple[Row, Row]]] = defaultdict(list)
    for r in remedy:
        b = base.get(_cell(r))
        if b is not None:
            groups[(_cell(r)[0], _cell(r)[2])].append((b, r))
    out = ["| channel | N | pairs | identical | all arrived paper / remedy | worst completion (s) paper / "
           "remedy | T paper (s) | T remedy (s) | changed runs (path, seed: paper -> remedy completion) |",
           "|---|---|---|---|---|---|---|---|---|"]
    for (ch, n) in sorted(groups, key=lambda k: (k[0] != "ideal", k[1])):
        pairs = groups[(ch, n)]
        same = sum(_same(a, b) for a, b in pairs)
        pa = [a for a, _ in pairs]
        re_ = [b for _, b in pairs]
        t_pa = mean_ci(a["travel_time_s"] for a in pa if a["arrived_fraction"] == 1.0)
        t_re = mean_ci(b["travel_time_s"] for b in re_ if b["arrived_fraction"] == 1.0)
        changed = [f"{_cell(a)[1]} {_cell(a)[3]}: {_worst([a], 'completion_time_s')} -> "
                   f"{_worst([b], 'completion_time_s')}" for a, b in pairs if not _same(a, b)]
        arrived = [sum(r["arrived_fraction"] == 1.0 for r in rows) for rows in (pa, re_)]
        listed = "; ".join(changed[:8]) + (f" ... ({len(changed)} in all)" if len(changed) > 8 else "")
        out.append(f"| {ch} | {n} | {len(pairs)} | {same} | {arrived[0]} / {arrived[1]} "
                   f"| {_worst(pa, 'completion_time_s')} / {_worst(re_, 'completion_time_s')} "
                   f"| {t_pa.fmt(0)} | {t_re.fmt(0)} | {listed or '—'} |")
    return "\n".join(out)
