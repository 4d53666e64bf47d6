"""The core's metrics (an internal plugin): SR, GC, path-length weighted SR/GC, SPL, costs.

Definitions follow ALFRED and ObjectNav:

* ``sr``: fraction of episodes whose goal conditions are all met;
* ``gc``: Σ conditions met / Σ conditions over all episodes;
* ``plw_sr`` / ``plw_gc``: each episode's score weighted by ``min(1, L*/t)`` (L* the expert's
  action count, t the agent's), then averaged with weights L*: Σ s·min(1, L*/t)·L* / Σ L*;
* ``spl``: mean of s·ℓ/max(p, ℓ) with ℓ the shortest path and p the agent's path (metres);
  episodes without a known shortest path use L* and t (actions) instead.

Errored episodes count as failures with the conditions the environment reported.
"""

from __future__ import annotations

from collections.abc import Sequence
from statistics import fmean
from typing import Any

from .plugins import hookimpl
from .types import EpisodeResult

#: Keys every metrics.json carries (and every ``by_task_type`` entry).
CORE_KEYS: tuple[str, ...] = (
    "episodes",
    "sr",
    "gc",
    "plw_sr",
    "plw_gc",
    "spl",
    "steps_mean",
    "planner_calls_mean",
    "planner_latency_ms_mean",
    "tokens_in_mean",
    "tokens_out_mean",
    "parse_failures",
    "errors",
)


def _mean(values: Sequence[float]) -> float:
    return float(fmean(values)) if values else 0.0


def episode_gc(result: EpisodeResult) -> float:
    """The episode's fraction of goal conditions met (1.0 for a success)."""
    if result.success:
        return 1.0
    return result.conditions_met / result.conditions_total if result.conditions_total else 0.0


def path_weight(result: EpisodeResult) -> float:
    """ALFRED's ``min(1, L*/t)``; 1 when L* is unknown, 0 for a zero-length success-less run."""
    if not result.expert_length:
        return 1.0
    return min(1.0, result.expert_length / max(result.steps, 1))


def spl_term(result: EpisodeResult) -> float:
    if not result.success:
        return 0.0
    if result.shortest_path_m is not None:
        shortest = result.shortest_path_m
        return shortest / max(result.path_length_m, shortest) if shortest > 0 else 1.0
    return path_weight(result)


def summarize(results: Sequence[EpisodeResult]) -> dict[str, Any]:
    """The core metrics over ``results``."""
    n = len(results)
    total_conditions = sum(r.conditions_total for r in results)
    met = sum(min(r.conditions_met, r.conditions_total) if not r.success else r.conditions_total for r in results)
    weights = [float(r.expert_length or 1) for r in results]
    weight_sum = sum(weights)
    calls = [r.planner_calls for r in results]
    return {
        "episodes": n,
        "sr": _mean([float(r.success) for r in results]),
        "gc": met / total_conditions if total_conditions else _mean([episode_gc(r) for r in results]),
        "plw_sr": sum(float(r.success) * path_weight(r) * w for r, w in zip(results, weights)) / weight_sum
        if n
        else 0.0,
        "plw_gc": sum(episode_gc(r) * path_weight(r) * w for r, w in zip(results, weights)) / weight_sum
        if n
        else 0.0,
        "spl": _mean([spl_term(r) for r in results]),
        "steps_mean": _mean([r.steps for r in results]),
        "planner_calls_mean": _mean(calls),
        "planner_latency_ms_mean": sum(r.planner_latency_ms for r in results) / sum(calls) if sum(calls) else 0.0,
        "tokens_in_mean": _mean([r.tokens_in for r in results]),
        "tokens_out_mean": _mean([r.tokens_out for r in results]),
        "parse_failures": sum(r.parse_failures for r in results),
        "errors": sum(1 for r in results if r.error),
    }


@hookimpl
def step_compute_metrics(results: list[EpisodeResult]) -> dict[str, Any]:
    return summarize(results)
