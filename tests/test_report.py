"""step-report: tables from real run folders, the failure-mode rules, files written, user errors."""

from __future__ import annotations

import csv
import io
import json
import shutil
from pathlib import Path

import pytest

from step_framework.metrics import wilson_interval
from step_framework.report import failures as fm
from step_framework.report import all_tables, group_runs, load_runs, tab2, tab3, tab4, tab5
from step_framework.report.cli import main, read_rooms
from step_framework.report.output import failure_episodes_csv
from step_framework.report.runs import planner_label
from step_framework.report.tables import failure_table
from step_framework.types import EpisodeResult

ROOT = Path(__file__).resolve().parents[1]
#: Frozen copies of three protocol run folders as committed in 1df77bf (before the honest parser),
#: so that rerunning the protocol in results/protocol/ does not move this test's numbers.
PROTOCOL = Path(__file__).parent / "data" / "report_runs"
REAL = ("full-test_seen", "full-test_unseen", "no-map-test_seen")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    """A sweep folder holding copies of real run folders (metrics, recipe, results)."""
    folder = tmp_path_factory.mktemp("sweep")
    for name in REAL:
        (folder / name).mkdir()
        for file in ("metrics.json", "recipe.yaml", "results.jsonl"):
            shutil.copy(PROTOCOL / name / file, folder / name / file)
    return folder


def _metrics(folder: Path) -> dict:
    return json.loads((folder / "metrics.json").read_text())


def _csv_dicts(table) -> list[dict]:
    return [dict(zip(table.csv_columns, row)) for row in table.csv_rows]


# --------------------------------------------------------------------------- reading


def test_a_sweep_folder_gives_its_runs_in_folder_order(sweep):
    runs = load_runs([sweep])
    assert [r.path.name for r in runs] == sorted(REAL)
    full = runs[0]
    assert (full.name, full.split, full.seed, full.oracle) == ("full", "test_seen", 0, ("segmentation",))
    assert len(full.results) == 200


def test_runs_keep_the_order_given_and_globs_expand(sweep):
    runs = load_runs([sweep / "no-map-test_seen", str(sweep / "full-*")])
    assert [r.path.name for r in runs] == ["no-map-test_seen", "full-test_seen", "full-test_unseen"]


# --------------------------------------------------------------------------- tables


def test_tab3_numbers_are_the_metrics_json_values_with_their_interval(sweep):
    table = tab3(group_runs(load_runs([sweep])))
    for row in _csv_dicts(table):
        m = _metrics(sweep / f"{row['recipe']}-{row['split']}")
        assert row["sr"] == m["sr"] and [row["sr_ci95_lo"], row["sr_ci95_hi"]] == m["sr_ci95"]
        assert (row["gc"], row["plw_sr"], row["plw_gc"]) == (m["gc"], m["plw_sr"], m["plw_gc"])
        assert row["oracle"] == "segmentation"
    full_seen = dict(zip(table.columns, table.rows[0]))
    assert full_seen["SR [95 % CI]"] == "68.0 [61.2, 74.1]" and full_seen["planner"] == "heuristic"
    assert dict(zip(table.columns, table.rows[2]))["episodes"] == "98 of 200 (unfinished)"  # no-map on test_seen was interrupted


def test_tab2_puts_seen_and_unseen_side_by_side_with_the_delta(sweep):
    table = tab2(group_runs(load_runs([sweep])))
    rows = {r["recipe"]: r for r in _csv_dicts(table)}
    seen, unseen = _metrics(sweep / "full-test_seen"), _metrics(sweep / "full-test_unseen")
    full = rows["full"]
    assert (full["seen_sr"], full["unseen_sr"]) == (seen["sr"], unseen["sr"])
    assert full["unseen_sr_ci95_lo"] == unseen["sr_ci95"][0]
    assert full["delta_sr"] == pytest.approx(unseen["sr"] - seen["sr"])
    assert full["delta_gc"] == pytest.approx(unseen["gc"] - seen["gc"])
    assert table.rows[0][-2] == f"{100 * (unseen['sr'] - seen['sr']):+.1f}"
    assert rows["no-map"]["unseen_split"] is None and table.rows[1][-1] == "—"  # no unseen run: no Δ


def test_several_seeds_show_the_mean_the_range_and_a_pooled_interval(sweep, tmp_path):
    for seed, sr in ((1, 0.5), (2, 0.6)):
        folder = tmp_path / f"seed{seed}"
        shutil.copytree(sweep / "full-test_seen", folder)
        metrics = _metrics(folder) | {"sr": sr}
        (folder / "metrics.json").write_text(json.dumps(metrics))
        recipe = (folder / "recipe.yaml").read_text().replace("seed: 0", f"seed: {seed}", 1)
        (folder / "recipe.yaml").write_text(recipe)
    groups = group_runs(load_runs([tmp_path]))
    assert len(groups) == 1 and groups[0].seeds == [1, 2]
    row = _csv_dicts(tab3(groups))[0]
    assert row["sr"] == pytest.approx(0.55) and (row["sr_seed_min"], row["sr_seed_max"]) == (0.5, 0.6)
    assert [row["sr_ci95_lo"], row["sr_ci95_hi"]] == list(wilson_interval(220, 400))
    table = tab3(groups)
    assert dict(zip(table.columns, table.rows[0]))["SR [95 % CI]"] == "55.0 [50.1, 59.8] (seeds 50.0–60.0)"


def test_runs_of_one_recipe_with_other_overrides_are_rows_of_their_own(sweep, tmp_path):
    """Not seeds of one configuration: each keeps its folder's name, and its own numbers."""
    for folder_name, workers, steps, sr in (("a", 2, 1000, 0.5), ("b", 1, 1000, 0.6), ("c", 2, 500, 0.2)):
        folder = tmp_path / folder_name
        shutil.copytree(sweep / "full-test_seen", folder)
        (folder / "metrics.json").write_text(json.dumps(_metrics(folder) | {"sr": sr}))
        recipe = (folder / "recipe.yaml").read_text()
        assert "max_steps: 1000" in recipe and "workers: 2" in recipe
        recipe = recipe.replace("max_steps: 1000", f"max_steps: {steps}").replace("workers: 2", f"workers: {workers}")
        (folder / "recipe.yaml").write_text(recipe)
    groups = group_runs(load_runs([tmp_path]))
    assert [(g.name, len(g.runs)) for g in groups] == [("full [a]", 2), ("full [c]", 1)]  # workers: how it ran
    assert [row[0] for row in tab3(groups).rows] == ["`full [a]`", "`full [c]`"]
    assert [row["sr"] for row in _csv_dicts(tab3(groups))] == [pytest.approx(0.55), 0.2]
    failed = list(csv.DictReader(io.StringIO(failure_episodes_csv(groups))))
    assert {row["recipe"] for row in failed} == {"full [a]", "full [c]"}


def test_every_table_names_the_planner_of_each_row_with_the_weights_it_pins(sweep, tmp_path):
    learned = tmp_path / "learned"
    shutil.copytree(sweep / "full-test_seen", learned)
    recipe = (learned / "recipe.yaml").read_text()
    heuristic = "planner:\n  type: heuristic\n  params:\n"
    assert heuristic in recipe
    pinned = "planner:\n  type: step_lite\n  params:\n    sha256: a060f264f311d0e1c4bb\n"
    (learned / "recipe.yaml").write_text(recipe.replace(heuristic, pinned, 1))
    groups = group_runs(load_runs([sweep / "full-test_seen", learned]))
    assert [g.planner_text for g in groups] == ["heuristic", "step_lite a060f264"]
    for table in all_tables([r for g in groups for r in g.runs]):
        if not table.rows:
            continue
        assert table.columns[:2] == ["recipe", "planner"] and table.csv_columns[:2] == ["recipe", "planner"], table.key
        assert {row[1] for row in table.rows} <= {"heuristic", "step_lite a060f264", "heuristic; step_lite a060f264"}
    assert planner_label({"planner": {"type": "qwen_vl", "params": {"model": "/models/STEP-7B"}}}) == "qwen_vl STEP-7B"
    assert planner_label({}) == "—"


def test_tab4_is_the_planner_cost_of_metrics_json(sweep):
    row = _csv_dicts(tab4(group_runs(load_runs([sweep / "full-test_seen"]))))[0]
    m = _metrics(sweep / "full-test_seen")
    assert row["calls_per_episode"] == m["planner_calls_mean"]
    assert row["latency_ms_per_call"] == m["planner_latency_ms_mean"]
    assert row["tokens_in_per_episode"] == m["tokens_in_mean"] == row["tokens_in_per_call"] * m["planner_calls_mean"]


def test_tab5_pools_a_real_run_s_objectnav_episodes_as_its_metrics_do(sweep):
    runs = load_runs([sweep / "full-test_seen"])
    row = _csv_dicts(tab5(group_runs(runs)))[0]
    nav = _metrics(sweep / "full-test_seen")["by_task_type"]["objectnav"]
    assert (row["all_n"], row["all_sr"], row["all_spl"]) == (nav["episodes"], nav["sr"], nav["spl"])
    assert row["unknown_n"] == 25  # the results of this run name no room


def _nav(episode_id: str, success: bool, room: str | None = None, shortest: float = 2.0, path: float = 4.0):
    extra = {"target_room": room} if room else {}
    return EpisodeResult(episode_id, "objectnav", success=success, conditions_met=int(success), conditions_total=1,
                         shortest_path_m=shortest, path_length_m=path, extra=extra)


def test_tab5_groups_by_target_room_from_the_results_or_a_rooms_file(sweep):
    run = load_runs([sweep / "full-test_seen"])[0]
    run.results = [_nav("a", True, "Kitchen"), _nav("b", False, "Kitchen"), _nav("c", True, path=2.0),
                   _nav("d", True, "Bedroom"), EpisodeResult("e", "pick_and_place_simple")]
    table = tab5(group_runs([run]), rooms={"c": "Bathroom", "d": "Kitchen"})  # the result's own room wins
    row = _csv_dicts(table)[0]
    assert [c for c in table.csv_columns if c.endswith("_n")] == ["Kitchen_n", "Bedroom_n", "Bathroom_n", "all_n"]
    assert (row["Kitchen_n"], row["Kitchen_sr"], row["Kitchen_spl"]) == (2, 0.5, 0.25)
    assert [row["Kitchen_sr_ci95_lo"], row["Kitchen_sr_ci95_hi"]] == list(wilson_interval(1, 2))
    assert (row["Bathroom_sr"], row["Bathroom_spl"]) == (1.0, 1.0)
    assert row["average_sr"] == pytest.approx((0.5 + 1 + 1) / 3)  # the mean over room types, as the paper's
    assert row["all_n"] == 4


def test_a_rooms_file_takes_room_records_or_episode_records(tmp_path):
    path = tmp_path / "rooms.jsonl"
    path.write_text('{"episode_id": "x", "target_room": "Kitchen"}\n\n'
                    '{"episode_id": "y", "info": {"target_room": "Bedroom"}}\n{"episode_id": "z"}\n')
    assert read_rooms([path]) == {"x": "Kitchen", "y": "Bedroom"}


# --------------------------------------------------------------------------- failure modes, a test per rule


def _failed(stop_reason: str = "max_steps", failures: dict | None = None, **kw) -> EpisodeResult:
    extra = {} if failures is None else {"failures": failures, "subgoal_index": 0, "subgoals": 2}
    return EpisodeResult("e", "pick_and_place_simple", stop_reason=stop_reason, extra=extra, **kw)


def test_a_success_has_no_failure_mode():
    assert fm.failure_mode(EpisodeResult("e", "t", success=True)) is None


def test_rule_1_an_error_is_an_error_before_anything_else():
    assert fm.failure_mode(_failed("error", {"no_target": 5}, error="Traceback ...")) == fm.ERROR
    assert fm.failure_mode(_failed("stop", error="boom")) == fm.ERROR


def test_rule_2_finishing_after_many_failures_is_the_largest_failure_group():
    """The planner gave its subgoals up: 51 failures on 269 calls (a real valid_unseen episode)."""
    gave_up = _failed("stop", {"not_reached": 1, "unreachable": 46, "not_held": 4}, planner_calls=269)
    assert fm.failure_mode(gave_up) == fm.NAVIGATION
    assert fm.failure_mode(_failed("subgoals_done", {"not_visible": 3}, planner_calls=30)) == fm.INTERACTION
    assert fm.failure_mode(_failed("stop", {"blocked": 3}, planner_calls=31)) == fm.MISALIGNMENT  # under 10 %
    assert fm.failure_mode(_failed("stop", {"blocked": 2}, planner_calls=5)) == fm.MISALIGNMENT  # under 3
    assert fm.failure_mode(_failed("stop", {"unreachable": 9}, planner_calls=20, shortest_path_m=3.0)) == fm.NAVIGATION


def test_rule_3_a_navigation_episode_that_stopped_short_is_an_object_search_failure():
    assert fm.failure_mode(_failed("stop", {"blocked": 4}, planner_calls=50, shortest_path_m=3.0)) == fm.SEARCH
    assert fm.failure_mode(_failed("stop", shortest_path_m=3.0)) == fm.SEARCH


def test_rule_4_finishing_every_subgoal_without_the_goal_is_instruction_misalignment():
    for reason in ("stop", "subgoals_done"):
        assert fm.failure_mode(_failed(reason, {"not_visible": 2}, planner_calls=40)) == fm.MISALIGNMENT
        assert fm.failure_mode(_failed(reason)) == fm.MISALIGNMENT  # older records too


def test_rule_5_an_older_record_out_of_steps_is_only_a_step_limit():
    assert fm.failure_mode(_failed("max_steps")) == fm.LIMIT
    assert fm.failure_mode(_failed("max_decisions")) == fm.LIMIT


def test_rule_6_an_older_record_that_hit_the_failure_limit_is_unknown():
    assert fm.failure_mode(_failed("max_failed_actions", failed_actions=10)) == fm.UNKNOWN


def test_rule_7_mostly_no_target_is_a_segmentation_failure_unless_segmentation_was_exact():
    record = _failed("max_failed_actions", {"no_target": 6, "not_visible": 4})
    assert fm.failure_mode(record) == fm.SEGMENTATION
    assert fm.failure_mode(record, oracle_segmentation=True) == fm.INTERACTION


def test_rule_8_mostly_interaction_codes_is_an_interaction_failure():
    record = _failed("max_failed_actions", {"not_visible": 3, "out_of_reach": 3, "blocked": 4, "no_target": 1})
    assert fm.failure_mode(record) == fm.INTERACTION


def test_rule_9_mostly_navigation_codes_is_a_navigation_failure():
    record = _failed("max_steps", {"blocked": 5, "unreachable": 2, "not_visible": 3})
    assert fm.failure_mode(record) == fm.NAVIGATION


def test_rule_10_out_of_steps_without_any_failure_is_an_object_search_failure():
    assert fm.failure_mode(_failed("max_steps", {})) == fm.SEARCH


def test_rule_11_anything_else_is_unknown():
    assert fm.failure_mode(_failed("max_failed_actions", {})) == fm.UNKNOWN


def test_ties_between_groups_go_to_the_group_listed_first():
    assert fm.failure_mode(_failed("max_steps", {"no_target": 2, "not_visible": 2, "blocked": 2})) == fm.SEGMENTATION
    assert fm.failure_mode(_failed("max_steps", {"not_visible": 2, "blocked": 2})) == fm.INTERACTION


def test_every_failure_code_belongs_to_one_group():
    from step_framework.types import FailureCode

    groups = (fm.SEGMENTATION_CODES, fm.INTERACTION_CODES, fm.NAVIGATION_CODES)
    assert all(sum(code.value in g for g in groups) == 1 for code in FailureCode)


def test_the_breakdown_of_a_real_run_counts_every_failed_episode(sweep):
    groups = group_runs(load_runs([sweep / "full-test_seen"]))
    row = _csv_dicts(failure_table(groups))[0]
    m = _metrics(sweep / "full-test_seen")
    assert row["failed"] == round((1 - m["sr"]) * m["episodes"]) == 64
    # an older run: no failure counts, so only the facts of its record
    assert set(row) - {"recipe", "planner", "split", "episodes", "failed"} <= {fm.MISALIGNMENT, fm.SEARCH, fm.LIMIT, fm.UNKNOWN}


# --------------------------------------------------------------------------- the command


def test_the_command_writes_markdown_csv_and_charts(sweep, tmp_path, capsys):
    out = tmp_path / "report"
    assert main([str(sweep), "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"report.md", "tab2.csv", "tab3.csv", "tab4.csv", "tab5.csv", "failures.csv", "failure_episodes.csv",
            "ladder.png", "ladder.svg", "failures.png", "failures.svg"} <= names
    report = (out / "report.md").read_text()
    assert "Tab. 2" in report and "Tab. 5" in report and "68.0 [61.2, 74.1]" in report
    assert (out / "ladder.png").read_bytes()[:4] == b"\x89PNG" and "<svg" in (out / "ladder.svg").read_text()
    with open(out / "tab3.csv") as fh:
        assert len(list(csv.DictReader(fh))) == 3
    with open(out / "failure_episodes.csv") as fh:
        assert len(list(csv.DictReader(fh))) == 64 + 56 + 47


def test_the_report_goes_beside_the_runs_by_default(sweep, capsys):
    assert main([str(sweep / "full-test_seen")]) == 0
    assert (sweep / "report" / "report.md").exists()
    assert len(load_runs([sweep])) == len(REAL)  # the report folder is not taken for a run


@pytest.mark.parametrize("case", ["missing", "empty", "no-metrics", "glob"])
def test_a_bad_path_exits_2_naming_it_without_a_traceback(tmp_path, capsys, case):
    bad = tmp_path / "nothing-here"
    if case == "empty":
        bad.mkdir()
    elif case == "no-metrics":
        bad.mkdir()
        (bad / "recipe.yaml").write_text("name: x\n")
    arg = str(tmp_path / "nothing-*") if case == "glob" else str(bad)
    assert main([arg, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and arg in err and "Traceback" not in err


def test_docs_list_every_failure_mode_and_rule():
    text = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    section = text[text.index("## Failure modes"):]
    assert all(f"| {mode} |" in section for mode in fm.MODES)
    rules = [line for line in section.splitlines() if line.startswith("| ") and line[2].isdigit()]
    documented = [line for line in fm.__doc__.splitlines() if line[:3].strip().isdigit()]
    assert len(rules) == len(documented) == 11


def test_objectnav_rooms_script_rebuilds_the_target_s_room_from_the_split_record():
    """scripts/objectnav_rooms.py (the --rooms file for sapien runs) finds the room the task's
    target stands in, from the seeds a split record keeps."""
    import importlib.util

    from step_plugins.sapien_env.params import SapienEnvParams
    from step_plugins.sapien_env.splits import SplitConfig, draw_candidate, episode_info

    spec_ = importlib.util.spec_from_file_location("objectnav_rooms", ROOT / "scripts" / "objectnav_rooms.py")
    script = importlib.util.module_from_spec(spec_)
    spec_.loader.exec_module(script)
    config = SplitConfig.from_params(SapienEnvParams(split="custom", episodes=1, task_types=["objectnav"]))
    candidate = next(c for a in range(12) if (c := draw_candidate(config, 0, a)) is not None)
    record = {"episode_id": "custom-0000", "task_type": "objectnav", "info": episode_info(candidate, 0, [])}
    rooms = script.rooms_of(json.loads(json.dumps(record)))
    target = candidate.layout.instances[candidate.task.subgoal_ids[0]]
    assert rooms["target"] == target.category == candidate.task.slots["obj"]
    assert rooms["target_room"] == candidate.layout.rooms[target.room].kind
    assert rooms["target_room"] in rooms["target_rooms"]
