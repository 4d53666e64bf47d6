"""The paper's tables (Tab. 2–5) and the failure-mode breakdown (Fig. 5), built from runs.

Runs of one recipe on one split with different seeds form a :class:`Group`; a group of several
seeds shows the mean over its seeds and, in parentheses, the per-seed range. SR always comes
with its Wilson 95 % interval (:func:`step_framework.metrics.wilson_interval`): a single run's is
its ``metrics.json``'s ``sr_ci95``; a group's is that of its seeds' episodes pooled.

Each :class:`Table` has two faces: ``columns``/``rows`` of text for Markdown, and
``csv_columns``/``csv_rows`` of plain numbers (fractions, not percent) for CSV.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from statistics import fmean
from typing import Any

from ..metrics import summarize, wilson_interval
from ..types import EpisodeResult
from .failures import MODES, breakdown
from .runs import Run

#: The paper's room types of Tab. 5, in its column order (others follow, sorted; unknown last).
ROOM_ORDER: tuple[str, ...] = ("Kitchen", "LivingRoom", "Bedroom", "Bathroom")
UNKNOWN_ROOM = "unknown"
#: Where an episode's target room is read from first (set by an environment; see docs/results.md).
TARGET_ROOM_KEY = "target_room"


@dataclass
class Table:
    """One table: text cells for Markdown and raw values for CSV."""

    key: str
    title: str
    columns: list[str]
    rows: list[list[str]] = field(default_factory=list)
    csv_columns: list[str] = field(default_factory=list)
    csv_rows: list[list[Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@dataclass
class Group:
    """The runs of one recipe on one split (one per seed)."""

    name: str
    split: str
    runs: list[Run]

    @property
    def label(self) -> str:
        return f"{self.name} ({self.split})" if self.split else self.name

    @property
    def seeds(self) -> list[int]:
        return [r.seed for r in self.runs]

    @property
    def episodes(self) -> int:
        return sum(int(r.metrics.get("episodes", 0)) for r in self.runs)

    @property
    def oracle_text(self) -> str:
        return "; ".join(dict.fromkeys(r.oracle_text for r in self.runs))

    @property
    def planner_text(self) -> str:
        return "; ".join(dict.fromkeys(r.planner for r in self.runs)) or "—"

    @property
    def results(self) -> list[EpisodeResult]:
        return [e for r in self.runs for e in r.results]

    def values(self, key: str) -> list[float]:
        return [float(v) for r in self.runs if isinstance(v := r.metrics.get(key), (int, float))]

    def mean(self, key: str) -> float | None:
        values = self.values(key)
        return fmean(values) if values else None

    def sr_ci95(self) -> tuple[float, float] | None:
        if len(self.runs) == 1:
            interval = self.runs[0].metrics.get("sr_ci95")
            return (float(interval[0]), float(interval[1])) if interval else None
        n = self.episodes
        successes = sum(round(float(r.metrics.get("sr", 0)) * int(r.metrics.get("episodes", 0))) for r in self.runs)
        return wilson_interval(successes, n)

    def episodes_text(self) -> str:
        text = str(self.episodes)
        unfinished = [r for r in self.runs if not r.complete]
        if unfinished:
            total = sum(int(r.metrics.get("episodes_in_split") or r.metrics.get("episodes", 0)) for r in self.runs)
            text += f" of {total} (unfinished)"
        return text


def group_runs(runs: Iterable[Run]) -> list[Group]:
    """Runs grouped by (recipe name, split, settings), in the order each group first appears: the
    seeds of one configuration form a group. Where one recipe name on one split has several
    configurations (other overrides), each group is named ``<recipe> [<its first folder>]``."""
    groups: dict[tuple[str, str, str], Group] = {}
    for run in runs:
        groups.setdefault((run.name, run.split, run.settings), Group(run.name, run.split, [])).runs.append(run)
    configurations = Counter((name, split) for name, split, _ in groups)
    for (name, split, _), group in groups.items():
        if configurations[name, split] > 1:
            group.name = f"{name} [{group.runs[0].path.name}]"
    return list(groups.values())


# --------------------------------------------------------------------------- formatting


def pct(value: float | None, digits: int = 1) -> str:
    return "—" if value is None else f"{100 * value:.{digits}f}"


def _interval_text(interval: tuple[float, float] | None) -> str:
    return "" if interval is None else f" [{pct(interval[0])}, {pct(interval[1])}]"


def metric_text(group: Group, key: str) -> str:
    """The group's mean of ``key`` in percent, with the per-seed range when it has several seeds."""
    values = group.values(key)
    if not values:
        return "—"
    text = pct(fmean(values))
    if len(values) > 1:
        text += f" ({pct(min(values))}–{pct(max(values))})"
    return text


def sr_text(group: Group) -> str:
    """SR in percent with its Wilson 95 % interval (and the per-seed range for several seeds)."""
    values = group.values("sr")
    if not values:
        return "—"
    text = pct(fmean(values)) + _interval_text(group.sr_ci95())
    if len(values) > 1:
        text += f" (seeds {pct(min(values))}–{pct(max(values))})"
    return text


def _number(value: float | None, digits: int = 1) -> str:
    return "—" if value is None else f"{value:,.{digits}f}"


def _ci(group: Group | None) -> list[Any]:
    interval = group.sr_ci95() if group else None
    return [interval[0], interval[1]] if interval else [None, None]


def _range(group: Group, key: str) -> list[Any]:
    values = group.values(key)
    return [min(values), max(values)] if values else [None, None]


# --------------------------------------------------------------------------- Tab. 2


def split_pairs(groups: Sequence[Group]) -> list[tuple[str, Group | None, Group | None]]:
    """(recipe, seen group, unseen group) for every recipe with a ``<prefix>_seen`` or
    ``<prefix>_unseen`` split (``test_*`` and ``valid_*`` pair separately), in order."""
    pairs: dict[tuple[str, str], list[Group | None]] = {}
    for group in groups:
        prefix, _, side = group.split.rpartition("_")
        if side not in ("seen", "unseen") or not prefix:
            continue
        pair = pairs.setdefault((group.name, prefix), [None, None])
        pair[0 if side == "seen" else 1] = group
    return [(name, seen, unseen) for (name, _), (seen, unseen) in pairs.items()]


def _delta(seen: Group | None, unseen: Group | None, key: str) -> float | None:
    a, b = (g.mean(key) if g else None for g in (seen, unseen))
    return None if a is None or b is None else b - a


def tab2(groups: Sequence[Group]) -> Table:
    """Tab. 2: SR, GC, PLW-SR and PLW-GC on the seen and unseen split of each recipe, and Δ."""
    keys = ("gc", "plw_sr", "plw_gc")
    side_columns = ["SR [95 % CI]", "GC", "PLW-SR", "PLW-GC"]
    table = Table(
        "tab2",
        "Tab. 2: seen and unseen splits (percent; Δ = unseen − seen, points)",
        ["recipe", "planner", "seen split (n)", *(f"seen {c}" for c in side_columns), "unseen split (n)",
         *(f"unseen {c}" for c in side_columns), "Δ SR", "Δ GC"],
        csv_columns=["recipe", "planner", *(f"{side}_{c}" for side in ("seen", "unseen")
                                 for c in ("split", "episodes", "seeds", "sr", "sr_ci95_lo", "sr_ci95_hi", *keys)),
                     "delta_sr", "delta_gc"],
    )
    for name, seen, unseen in split_pairs(groups):
        planner = "; ".join(dict.fromkeys(g.planner_text for g in (seen, unseen) if g is not None))
        row = [f"`{name}`", planner]
        csv_row: list[Any] = [name, planner]
        for group in (seen, unseen):
            if group is None:
                row += ["—"] * 5
                csv_row += [None] * 9
                continue
            row += [f"{group.split} ({group.episodes_text()})", sr_text(group), *(metric_text(group, k) for k in keys)]
            csv_row += [group.split, group.episodes, len(group.runs), group.mean("sr"), *_ci(group),
                        *(group.mean(k) for k in keys)]
        d_sr, d_gc = _delta(seen, unseen, "sr"), _delta(seen, unseen, "gc")
        row += [_signed(d_sr), _signed(d_gc)]
        csv_row += [d_sr, d_gc]
        table.rows.append(row)
        table.csv_rows.append(csv_row)
    if not table.rows:
        table.notes.append("No recipe was run on a *_seen or *_unseen split.")
    return table


def _signed(value: float | None) -> str:
    return "—" if value is None else f"{100 * value:+.1f}"


# --------------------------------------------------------------------------- Tab. 3


def tab3(groups: Sequence[Group]) -> Table:
    """Tab. 3: the ablation ladder, one row per recipe and split in the order given."""
    keys = ("gc", "plw_sr", "plw_gc")
    table = Table(
        "tab3",
        "Tab. 3: ablation ladder (percent)",
        ["recipe", "planner", "split", "seeds", "episodes", "SR [95 % CI]", "GC", "PLW-SR", "PLW-GC", "oracle"],
        csv_columns=["recipe", "planner", "split", "seeds", "episodes", "complete", "sr", "sr_ci95_lo", "sr_ci95_hi",
                     "sr_seed_min", "sr_seed_max", *keys, "oracle"],
    )
    for group in groups:
        table.rows.append([f"`{group.name}`", group.planner_text, group.split or "—", ", ".join(map(str, group.seeds)),
                           group.episodes_text(), sr_text(group), *(metric_text(group, k) for k in keys),
                           group.oracle_text])
        table.csv_rows.append([group.name, group.planner_text, group.split, " ".join(map(str, group.seeds)), group.episodes,
                               all(r.complete for r in group.runs), group.mean("sr"), *_ci(group),
                               *_range(group, "sr"), *(group.mean(k) for k in keys), group.oracle_text])
    return table


# --------------------------------------------------------------------------- Tab. 4


def tab4(groups: Sequence[Group]) -> Table:
    """Tab. 4: planner cost: tokens in/out per episode and per call, latency per call, calls per episode."""
    table = Table(
        "tab4",
        "Tab. 4: planner cost (means over episodes)",
        ["recipe", "planner", "split", "episodes", "tokens in / ep", "tokens out / ep", "tokens in / call",
         "tokens out / call", "latency / call (ms)", "calls / ep"],
        csv_columns=["recipe", "planner", "split", "episodes", "tokens_in_per_episode", "tokens_out_per_episode",
                     "tokens_in_per_call", "tokens_out_per_call", "latency_ms_per_call", "calls_per_episode"],
    )
    for group in groups:
        calls = group.mean("planner_calls_mean")
        tin, tout = group.mean("tokens_in_mean"), group.mean("tokens_out_mean")
        per_call = [t / calls if t is not None and calls else None for t in (tin, tout)]
        latency = group.mean("planner_latency_ms_mean")
        table.rows.append([f"`{group.name}`", group.planner_text, group.split or "—", group.episodes_text(), _number(tin, 0),
                           _number(tout, 0), _number(per_call[0], 0), _number(per_call[1], 0),
                           _number(latency, 1), _number(calls, 1)])
        table.csv_rows.append([group.name, group.planner_text, group.split, group.episodes, tin, tout, *per_call,
                               latency, calls])
    return table


# --------------------------------------------------------------------------- Tab. 5


def target_room(result: EpisodeResult, rooms: dict[str, str] | None = None) -> str:
    """The room type of a navigation episode's target: ``result.extra["target_room"]``, else
    ``rooms[episode_id]`` (a join with the split's episodes), else ``unknown``."""
    room = result.extra.get(TARGET_ROOM_KEY) or (rooms or {}).get(result.episode_id)
    return str(room) if room else UNKNOWN_ROOM


def _room_key(room: str) -> tuple[int, str]:
    if room in ROOM_ORDER:
        return ROOM_ORDER.index(room), room
    return (len(ROOM_ORDER) + (room == UNKNOWN_ROOM), room)


def tab5(groups: Sequence[Group], rooms: dict[str, str] | None = None) -> Table:
    """Tab. 5: ObjectNav SR [95 % CI] and SPL by the target's room type; the average is the mean
    over the room types (as the paper's), ``all`` pools every navigation episode."""
    navigation = [(g, [r for r in g.results if r.shortest_path_m is not None]) for g in groups]
    navigation = [(g, results) for g, results in navigation if results]
    room_types = sorted({target_room(r, rooms) for _, results in navigation for r in results}, key=_room_key)
    columns = ["recipe", "planner", "split"]
    csv_columns = ["recipe", "planner", "split"]
    for room in [*room_types, "all"]:
        columns += [f"{room} SR [95 % CI] (n)", f"{room} SPL"]
        csv_columns += [f"{room}_n", f"{room}_sr", f"{room}_sr_ci95_lo", f"{room}_sr_ci95_hi", f"{room}_spl"]
    columns += ["average SR", "average SPL"]
    csv_columns += ["average_sr", "average_spl"]
    table = Table("tab5", "Tab. 5: ObjectNav by target room type (percent)", columns, csv_columns=csv_columns)
    for group, results in navigation:
        row = [f"`{group.name}`", group.planner_text, group.split or "—"]
        csv_row: list[Any] = [group.name, group.planner_text, group.split]
        per_room: dict[str, list[EpisodeResult]] = {room: [] for room in room_types}
        for r in results:
            per_room[target_room(r, rooms)].append(r)
        known = []
        for room, members in [*per_room.items(), ("all", results)]:
            if not members:
                row += ["— (0)", "—"]
                csv_row += [0, None, None, None, None]
                continue
            m = summarize(members)
            interval = m["sr_ci95"]
            row += [f"{pct(m['sr'])}{_interval_text(tuple(interval))} ({len(members)})", pct(m["spl"])]
            csv_row += [len(members), m["sr"], *interval, m["spl"]]
            if room not in ("all", UNKNOWN_ROOM):
                known.append(m)
        average = [fmean(m[k] for m in known) if known else None for k in ("sr", "spl")]
        row += [pct(average[0]), pct(average[1])]
        csv_row += average
        table.rows.append(row)
        table.csv_rows.append(csv_row)
    if not navigation:
        table.notes.append("No run holds navigation (ObjectNav) episodes.")
    elif UNKNOWN_ROOM in room_types:
        table.notes.append("`unknown`: the episode's result holds no target room and no --rooms file names it "
                           "(docs/results.md, \"Tab. 5\").")
    if len(groups) and any(len(g.runs) > 1 for g, _ in navigation):
        table.notes.append("Groups of several seeds pool their episodes.")
    return table


# --------------------------------------------------------------------------- Fig. 5


def failure_counts(group: Group) -> dict[str, int]:
    """Failed episodes of the group by failure mode (seeds pooled)."""
    counts: dict[str, int] = {}
    for run in group.runs:
        for mode, n in breakdown(run.results, run.oracle).items():
            counts[mode] = counts.get(mode, 0) + n
    return counts


def failure_table(groups: Sequence[Group]) -> Table:
    """Fig. 5 as a table: each run's failed episodes by mode, as counts and percent of its failures."""
    all_counts = [failure_counts(g) for g in groups]
    modes = [m for m in MODES if any(c.get(m) for c in all_counts)]
    table = Table(
        "failures",
        "Fig. 5: failure modes (failed episodes; percent of the failures)",
        ["recipe", "planner", "split", "failed", *modes],
        csv_columns=["recipe", "planner", "split", "episodes", "failed", *modes],
    )
    for group, counts in zip(groups, all_counts):
        failed = sum(counts.values())
        cells = [f"{counts.get(m, 0)} ({pct(counts.get(m, 0) / failed, 0)})" if failed else "0" for m in modes]
        table.rows.append([f"`{group.name}`", group.planner_text, group.split or "—", f"{failed} of {len(group.results)}",
                           *cells])
        table.csv_rows.append([group.name, group.planner_text, group.split, len(group.results), failed,
                               *(counts.get(m, 0) for m in modes)])
    table.notes.append("Rules: step_framework/report/failures.py (docs/results.md, \"Failure modes\").")
    return table


def all_tables(runs: Sequence[Run], rooms: dict[str, str] | None = None) -> list[Table]:
    """Tab. 2, 3, 4, 5 and the failure breakdown over ``runs``."""
    groups = group_runs(runs)
    builders: list[Callable[[], Table]] = [lambda: tab2(groups), lambda: tab3(groups), lambda: tab4(groups),
                                           lambda: tab5(groups, rooms), lambda: failure_table(groups)]
    return [build() for build in builders]
