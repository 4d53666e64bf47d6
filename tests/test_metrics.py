"""SR, GC, PLW-SR/GC and SPL as ALFRED and ObjectNav define them."""

from __future__ import annotations

from pathlib import Path

import pytest

from step_framework.cli import format_metrics, format_timing
from step_framework.errors import UserError
from step_framework.metrics import CORE_KEYS, compute_metrics, summarize, wilson_interval
from step_framework.plugins import load_plugins
from step_framework.types import EpisodeResult


def r(success, met, total, steps, expert, path=0.0, shortest=None, **kw) -> EpisodeResult:
    return EpisodeResult("e", "t", success=success, conditions_met=met, conditions_total=total, steps=steps,
                         expert_length=expert, path_length_m=path, shortest_path_m=shortest, **kw)


def test_alfred_style_figures():
    results = [
        r(True, 2, 2, 20, 10),   # success, took twice the expert's actions -> weight 0.5
        r(False, 1, 3, 30, 30),  # 1/3 conditions
        r(True, 1, 1, 5, 10),    # faster than the expert: weight capped at 1
    ]
    m = summarize(results)
    assert m["episodes"] == 3
    assert m["sr"] == pytest.approx(2 / 3)
    assert m["gc"] == pytest.approx((2 + 1 + 1) / (2 + 3 + 1))
    assert m["plw_sr"] == pytest.approx((1 * 0.5 * 10 + 0 + 1 * 1 * 10) / 50)
    assert m["plw_gc"] == pytest.approx((1 * 0.5 * 10 + (1 / 3) * 1 * 30 + 1 * 1 * 10) / 50)
    assert set(CORE_KEYS) <= set(m)


def test_spl_uses_metric_paths_when_known():
    m = summarize([r(True, 1, 1, 10, 8, path=4.0, shortest=2.0), r(False, 0, 1, 10, 8, path=1.0, shortest=1.0),
                   r(True, 1, 1, 3, 3, path=1.5, shortest=2.0)])
    assert m["spl"] == pytest.approx((0.5 + 0 + 1.0) / 3)


def test_spl_averages_over_navigation_episodes_only():
    """Episodes without a shortest path (interaction tasks) neither count nor dilute SPL."""
    nav = [r(True, 1, 1, 10, 8, path=4.0, shortest=2.0), r(False, 0, 1, 10, 8, path=1.0, shortest=1.0)]
    alfred = [r(True, 2, 2, 20, 10, path=9.0), r(False, 0, 3, 30, 30, path=3.0)]
    assert summarize(nav + alfred)["spl"] == pytest.approx(0.5 / 2)
    assert summarize(alfred)["spl"] is None
    assert summarize([r(True, 1, 1, 0, 0, path=0.0, shortest=0.0)])["spl"] == 1.0  # started in the region


@pytest.mark.parametrize("k, n, lo, hi", [
    (17, 24, 0.5083, 0.8509),  # NOTES-learning: two dozen episodes, about 0.51-0.85
    (0, 24, 0.0, 0.1380),      # no success: the interval still has width
    (24, 24, 0.8620, 1.0),
    (1, 2, 0.0945, 0.9055),
    (0, 1, 0.0, 0.7935),
])
def test_wilson_interval_matches_hand_computed_values(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=1e-4)
    assert 0.0 <= got[0] <= k / n <= got[1] <= 1.0


def test_sr_ci95_is_reported_and_shown():
    results = [r(i < 17, 1 if i < 17 else 0, 1, 5, 5) for i in range(24)]
    m = summarize(results)
    assert m["sr"] == pytest.approx(17 / 24)
    assert m["sr_ci95"] == pytest.approx([0.5083, 0.8509], abs=1e-4)
    m["by_task_type"] = {"t": m.copy()}
    table = format_metrics(m)
    assert table.count("70.8 [ 50.8,  85.1]") == 2
    assert "SPL%" in table and "     -" in table  # SPL does not apply: shown as '-'
    assert table.endswith("oracle settings: none")
    assert format_metrics({**m, "oracle": ["segmentation", "goal"]}).endswith("oracle settings: segmentation, goal")
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_costs_and_errors():
    m = summarize([r(False, 0, 1, 4, 4, planner_calls=2, planner_latency_ms=30.0, tokens_in=100, tokens_out=10,
                     error="Traceback ..."), r(True, 1, 1, 4, 4, planner_calls=4, planner_latency_ms=30.0,
                                                tokens_in=300, tokens_out=30, parse_failures=1)])
    assert m["planner_calls_mean"] == 3
    assert m["planner_latency_ms_mean"] == pytest.approx(60.0 / 6)  # per call
    assert (m["tokens_in_mean"], m["tokens_out_mean"]) == (200, 20)
    assert m["errors"] == 1 and m["parse_failures"] == 1


def test_empty_results():
    m = summarize([])
    assert m["episodes"] == 0 and m["sr"] == 0.0 and m["spl"] is None and m["sr_ci95"] is None



def test_compute_metrics_merges_plugins_overall_and_per_task_type():
    results = [EpisodeResult("a", "pick", success=True, conditions_met=1, conditions_total=1, steps=4),
               EpisodeResult("b", "look", success=False, conditions_met=0, conditions_total=2, steps=9),
               EpisodeResult("c", "pick", success=True, conditions_met=2, conditions_total=2, steps=6)]
    metrics = compute_metrics(load_plugins(autoload=False), results)
    assert list(metrics)[: len(CORE_KEYS)] == list(CORE_KEYS)
    assert metrics["episodes"] == 3 and metrics["sr"] == pytest.approx(2 / 3)
    assert sorted(metrics["by_task_type"]) == ["look", "pick"]
    assert metrics["by_task_type"]["pick"]["episodes"] == 2 and metrics["by_task_type"]["pick"]["sr"] == 1.0
    clashing = load_plugins([str(Path(__file__).parent / "toy" / "clashing_metric_plugin.py")], autoload=False)
    with pytest.raises(UserError, match="metric 'sr' is computed by both"):
        compute_metrics(clashing, results)


def test_the_timing_line_gives_the_environment_s_share_and_the_rest_over_it():
    assert format_timing({"duration_s": 150.0, "environment_s": 100.0}) == (
        "time: episodes 150.0 s, the environment 100.0 s (67 %), the rest over the environment 0.500")
    assert format_timing({"duration_s": 3.0}) == ""  # a run made before the environment was timed
