"""Writing a report: ``report.md``, one CSV per table, and the charts (PNG and SVG)."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path

from ..run_folder import write_atomic
from .failures import MODES, failure_mode
from .tables import Group, Table, failure_counts

#: Chart files, without their suffix (each is written as .png and .svg).
LADDER_CHART = "ladder"
FAILURE_CHART = "failures"


def markdown(table: Table) -> str:
    """The table as GitHub Markdown, its title as a heading and its notes below."""
    lines = [f"### {table.title}", ""]
    if table.rows:
        lines.append("| " + " | ".join(table.columns) + " |")
        lines.append("|" + "---|" * len(table.columns))
        lines += ["| " + " | ".join(row) + " |" for row in table.rows]
    else:
        lines.append("(no rows)")
    if table.notes:
        lines += ["", *(f"_{note}_" for note in table.notes)]
    return "\n".join(lines) + "\n"


def csv_text(table: Table) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(table.csv_columns)
    for row in table.csv_rows:
        writer.writerow(["" if v is None else v for v in row])
    return buffer.getvalue()


def failure_episodes_csv(groups: Sequence[Group]) -> str:
    """One line per failed episode: where it stopped, its failure counts and the mode given."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["recipe", "planner", "split", "seed", "episode_id", "task_type", "stop_reason", "conditions_met",
                     "conditions_total", "subgoal_index", "subgoals", "failures", "mode"])
    for group in groups:
        for run in group.runs:
            exact = "segmentation" in run.oracle
            for r in run.results:
                mode = failure_mode(r, exact)
                if mode is None:
                    continue
                failures = r.extra.get("failures")
                counts = " ".join(f"{k}={v}" for k, v in sorted(failures.items())) if isinstance(failures, dict) else ""
                writer.writerow([group.name, run.planner, run.split, run.seed, r.episode_id, r.task_type, r.stop_reason,
                                 r.conditions_met, r.conditions_total, r.extra.get("subgoal_index", ""),
                                 r.extra.get("subgoals", ""), counts, mode])
    return buffer.getvalue()


def _bar_label(group: Group) -> str:
    """The group's name over its planner and split: a chart names the planner of each bar."""
    return "\n".join([group.name, ", ".join(p for p in (group.planner_text, group.split) if p and p != "—")])


def ladder_chart(groups: Sequence[Group], stem: Path) -> list[Path]:
    """The ablation ladder: SR per row of Tab. 3, with its 95 % interval as error bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    srs = [100 * (g.mean("sr") or 0.0) for g in groups]
    intervals = [g.sr_ci95() or (0.0, 0.0) for g in groups]
    low = [max(0.0, sr - 100 * lo) for sr, (lo, _) in zip(srs, intervals)]
    high = [max(0.0, 100 * hi - sr) for sr, (_, hi) in zip(srs, intervals)]
    fig, ax = plt.subplots(figsize=(max(4.0, 1.1 * len(groups) + 1.5), 3.6))
    xs = range(len(groups))
    ax.bar(xs, srs, color="#4c72b0", yerr=[low, high], capsize=4, ecolor="#333333")
    ax.set_xticks(list(xs), [_bar_label(g) for g in groups], fontsize=7, rotation=30, ha="right")
    ax.set_ylabel("SR (%), 95 % Wilson interval")
    ax.set_ylim(0, 100)
    ax.set_title("Ablation ladder")
    ax.grid(axis="y", alpha=0.3)
    return _save(fig, stem)


def failure_chart(groups: Sequence[Group], stem: Path) -> list[Path]:
    """Fig. 5 per run: a stacked bar of each run's failed episodes by mode, in percent (one
    colour per mode, tab10 in :data:`MODES` order), failed/episodes above each bar."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    counts = [failure_counts(g) for g in groups]
    modes = [m for m in MODES if any(c.get(m) for c in counts)]
    fig, ax = plt.subplots(figsize=(max(4.5, 1.1 * len(groups) + 3.5), 3.6))
    xs = list(range(len(groups)))
    bottom = [0.0] * len(groups)
    colours = plt.get_cmap("tab10").colors
    for mode in modes:
        shares = [100 * c.get(mode, 0) / sum(c.values()) if sum(c.values()) else 0.0 for c in counts]
        ax.bar(xs, shares, bottom=bottom, label=mode, color=colours[MODES.index(mode) % len(colours)])
        bottom = [b + s for b, s in zip(bottom, shares)]
    for x, c, group in zip(xs, counts, groups):  # how many failures each bar splits
        ax.text(x, 101, f"{sum(c.values())}/{len(group.results)}", ha="center", va="bottom", fontsize=6)
    ax.set_xticks(xs, [_bar_label(g) for g in groups], fontsize=7, rotation=30, ha="right")
    ax.set_ylabel("share of failed episodes (%)")
    ax.set_ylim(0, 108)
    ax.set_title("Failure modes")
    if modes:
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    return _save(fig, stem)


def _shown(path: Path) -> str:
    """``path`` relative to the current folder when it lies inside it."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _save(fig, stem: Path) -> list[Path]:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    for path in paths:
        fig.savefig(path, dpi=150)
    plt.close(fig)
    return paths


def write_report(tables: Sequence[Table], groups: Sequence[Group], out: Path, sources: Sequence[Path]) -> list[Path]:
    """Write ``report.md``, ``<table>.csv`` and the charts into ``out``; returns the files written."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for table in tables:
        path = out / f"{table.key}.csv"
        write_atomic(path, csv_text(table))
        written.append(path)
    episodes = out / "failure_episodes.csv"
    write_atomic(episodes, failure_episodes_csv(groups))
    written.append(episodes)
    if groups:
        written += ladder_chart(groups, out / LADDER_CHART)
        written += failure_chart(groups, out / FAILURE_CHART)
    parts = ["# STEP report", "", "Runs:", "", *(f"- `{_shown(p)}`" for p in sources), ""]
    parts += [markdown(t) for t in tables]
    parts += [f"![ablation ladder]({LADDER_CHART}.svg)", "", f"![failure modes]({FAILURE_CHART}.svg)", ""]
    report = out / "report.md"
    write_atomic(report, "\n".join(parts))
    return [report, *written]
