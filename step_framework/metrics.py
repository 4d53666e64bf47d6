"""The core's metrics (an internal plugin): SR, GC, path-length weighted SR/GC, SPL, costs.

Definitions follow ALFRED and ObjectNav:

* ``sr``: fraction of episodes whose goal conditions are all met;
* ``sr_ci95``: the Wilson 95 % score interval ``[lo, hi]`` of ``sr`` (``None`` without episodes);
* ``gc``: Σ conditions met / Σ conditions over all episodes;
* ``plw_sr`` / ``plw_gc``: each episode's score weighted by ``min(1, L*/t)`` (L* the expert's
  action count, t the agent's), then averaged with weights L*: Σ s·min(1, L*/t)·L* / Σ L*;
* ``spl``: mean of s·ℓ/max(p, ℓ) over the *navigation* episodes, with ℓ the geodesic shortest
  path to the success region and p the agent's path (metres); ``None`` when a run has none.

Which episodes are navigation episodes is read from :class:`EpisodeResult` alone, so the core
stays method- and benchmark-agnostic: by convention an environment sets ``shortest_path_m``
(copied from :attr:`EpisodeSpec.shortest_path_m`) only for episodes whose success is reaching
a region (ObjectNav), where SPL is defined. Interaction tasks (ALFRED) leave it ``None``; their
path efficiency is PLW-SR/GC. No task-type name is needed here.

Errored episodes count as failures with the conditions the environment reported.
:func:`compute_metrics` merges these with every other plugin's ``step_compute_metrics``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from statistics import fmean
from typing import Any

from .errors import UserError
from .plugins import Plugins, hookimpl
from .types import EpisodeResult

#: Keys every metrics.json carries (and every ``by_task_type`` entry).
CORE_KEYS: tuple[str, ...] = (
    "episodes",
    "sr",
    "sr_ci95",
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


#: Keys of :func:`summarize` measured with the wall clock (they differ between identical runs).
WALL_CLOCK_METRICS: tuple[str, ...] = ("planner_latency_ms_mean", "duration_s", "environment_s")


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


#: z of a two-sided 95 % normal interval.
Z95 = 1.96


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float] | None:
    """The Wilson score interval of ``successes`` in ``n`` trials (None when ``n`` is 0).

    Centre (k + z²/2)/(n + z²), half-width z·sqrt(k(n−k)/n + z²/4)/(n + z²); unlike the normal
    approximation it stays inside [0, 1] and is not empty at k = 0 or k = n."""
    if n <= 0:
        return None
    if not 0 <= successes <= n:
        raise ValueError(f"successes must lie in 0..{n}, got {successes}")
    z2 = z * z
    centre = (successes + z2 / 2) / (n + z2)
    half = z * math.sqrt(successes * (n - successes) / n + z2 / 4) / (n + z2)
    return max(0.0, centre - half), min(1.0, centre + half)


def is_navigation(result: EpisodeResult) -> bool:
    """Whether SPL applies to the episode: its environment gave a shortest path (see the module doc)."""
    return result.shortest_path_m is not None


def spl_term(result: EpisodeResult) -> float:
    """s·ℓ/max(p, ℓ) of a navigation episode (ℓ = 0, a start inside the success region, gives s)."""
    if result.shortest_path_m is None:
        raise ValueError(f"episode {result.episode_id!r} has no shortest path: SPL does not apply to it")
    if not result.success:
        return 0.0
    shortest = result.shortest_path_m
    return shortest / max(result.path_length_m, shortest) if shortest > 0 else 1.0


def summarize(results: Sequence[EpisodeResult]) -> dict[str, Any]:
    """The core metrics over ``results``."""
    n = len(results)
    total_conditions = sum(r.conditions_total for r in results)
    met = sum(min(r.conditions_met, r.conditions_total) if not r.success else r.conditions_total for r in results)
    weights = [float(r.expert_length or 1) for r in results]
    weight_sum = sum(weights)
    calls = [r.planner_calls for r in results]
    successes = sum(1 for r in results if r.success)
    interval = wilson_interval(successes, n)
    navigation = [r for r in results if is_navigation(r)]
    return {
        "episodes": n,
        "sr": successes / n if n else 0.0,
        "sr_ci95": list(interval) if interval is not None else None,
        "gc": met / total_conditions if total_conditions else _mean([episode_gc(r) for r in results]),
        "plw_sr": sum(float(r.success) * path_weight(r) * w for r, w in zip(results, weights)) / weight_sum
        if n
        else 0.0,
        "plw_gc": sum(episode_gc(r) * path_weight(r) * w for r, w in zip(results, weights)) / weight_sum
        if n
        else 0.0,
        "spl": float(fmean(spl_term(r) for r in navigation)) if navigation else None,
        "steps_mean": _mean([r.steps for r in results]),
        "planner_calls_mean": _mean(calls),
        "planner_latency_ms_mean": sum(r.planner_latency_ms for r in results) / sum(calls) if sum(calls) else 0.0,
        "tokens_in_mean": _mean([r.tokens_in for r in results]),
        "tokens_out_mean": _mean([r.tokens_out for r in results]),
        "parse_failures": sum(r.parse_failures for r in results),
        "errors": sum(1 for r in results if r.error),
        "duration_s": round(sum(r.duration_s for r in results), 3),
        "environment_s": round(sum(r.environment_s for r in results), 3),
    }


@hookimpl
def step_compute_metrics(results: list[EpisodeResult]) -> dict[str, Any]:
    return summarize(results)


def _merged(plugins: Plugins, results: list[EpisodeResult]) -> dict[str, Any]:
    """Every ``step_compute_metrics`` implementation's figures in one mapping, core keys first."""
    out: dict[str, Any] = {}
    owner: dict[str, str] = {}
    for impl in plugins.hook.step_compute_metrics.get_hookimpls():
        values = impl.function(results=results)
        for key, value in (values or {}).items():
            if key in out:
                raise UserError(
                    f"metric {key!r} is computed by both {owner[key]} and {impl.plugin_name}",
                    hint="rename the metric in one plugin, or uninstall one of them",
                )
            out[key], owner[key] = value, impl.plugin_name
    return {k: out[k] for k in CORE_KEYS if k in out} | {k: v for k, v in out.items() if k not in CORE_KEYS}


def compute_metrics(plugins: Plugins, results: list[EpisodeResult]) -> dict[str, Any]:
    """Merge every ``step_compute_metrics`` implementation's figures, overall and per task type
    (``by_task_type``); two plugins computing the same key is a :class:`UserError`."""
    metrics = _merged(plugins, results)
    by_type: dict[str, Any] = {}
    for task_type in sorted({r.task_type for r in results}):
        by_type[task_type] = _merged(plugins, [r for r in results if r.task_type == task_type])
    metrics["by_task_type"] = by_type
    return metrics
