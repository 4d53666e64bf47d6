"""The stage API's boundary: the 0.1.0 planner still runs with a warning; a wrong type stops the run."""

from __future__ import annotations

import json
import pickle
import warnings
from pathlib import Path

import pytest

from step_framework import hookimpl
from step_framework.cli import main
from step_framework.contract import StageChecks, StageContractError
from step_framework.errors import StageApiDeprecationWarning, UserError
from step_framework.runner import prepare, run_recipe
from step_framework.types import Decision, PlannerReply, Subgoal

TESTS = Path(__file__).parent
OLD = TESTS / "old_api_plugin" / "turn_planner.py"
TOY = TESTS / "toy" / "toy_plugin.py"


@pytest.fixture
def old_recipe(write_recipe, tmp_path):
    def make(stages: str, run: str = "") -> Path:
        return write_recipe(
            f"name: old\nplugins: ['{TOY}', '{OLD}']\n"
            "environment: {type: toy_grid, params: {episodes: 3}}\n"
            f"{stages}\nrun: {{out_dir: '{tmp_path / 'runs'}', {run}}}\n"
        )

    return make


class Replies:
    """Observer: every reply the loop hands to the hooks."""

    def __init__(self) -> None:
        self.replies: list[PlannerReply] = []

    @hookimpl
    def step_after_decision(self, run, episode, planner_input, reply):
        self.replies.append(reply)


def test_a_planner_written_for_0_1_0_runs_warns_once_and_keeps_its_reasoning(old_recipe):
    plugins, loaded = prepare(old_recipe("planner: {type: turn, params: {turns: 2}}"))
    seen = Replies()
    plugins.manager.register(seen)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        outcome = run_recipe(plugins, loaded, show_progress=False)
    assert [r.error for r in outcome.results] == [None, None, None]
    assert [r.steps for r in outcome.results] == [2, 2, 2] and outcome.metrics["errors"] == 0
    assert all(isinstance(r, PlannerReply) for r in seen.replies) and len(seen.replies) == 9
    assert [r.reasoning for r in seen.replies[:3]] == ["scanning", "scanning", "looked around"]
    messages = [str(w.message) for w in caught if issubclass(w.category, StageApiDeprecationWarning)]
    wrapped = [m for m in messages if "returned a Decision" in m]
    assert len(wrapped) == 1, messages  # once per stage, not once per call
    assert "planner 'turn' (TurnPlanner)" in wrapped[0] and "PlannerReply(decision, reasoning=...)" in wrapped[0]
    assert any(m.startswith("Decision(reasoning=...) is deprecated") for m in messages)
    assert all("CHANGELOG.md, 0.2.0" in m for m in messages)


@pytest.mark.parametrize("processes", [1, 2])
def test_step_run_shows_the_deprecation_and_succeeds(old_recipe, run_step, tmp_path, processes):
    recipe = old_recipe("planner: {type: turn, params: {turns: 1}}", run=f"workers: {processes}")
    ran = run_step([str(recipe), "-q"], cwd=tmp_path)
    assert ran.returncode == 0, ran.stderr
    shown = [line for line in ran.stderr.splitlines() if "StageApiDeprecationWarning" in line]
    # each of 3 places once per process that ran an episode: decide's bare Decision, each reasoning= line
    assert len(shown) in ({3} if processes == 1 else {3, 6}), ran.stderr
    assert all("PlannerReply" in line for line in shown) and "Traceback" not in ran.stderr


@pytest.mark.parametrize(
    ("stages", "said"),
    [
        ("planner: {type: spoken}", "planner 'spoken' (SpokenPlanner).decide() returned str; "
                                    "the planner protocol expects PlannerReply"),
        ("task_decomposer: {type: sentence}\nplanner: {type: turn}",
         "task_decomposer 'sentence' (SentenceDecomposer).decompose() returned str; "
         "the task_decomposer protocol expects list[Subgoal]"),
    ],
)
def test_a_stage_returning_a_wrong_type_stops_the_run_with_exit_2(old_recipe, tmp_path, capsys, stages, said):
    assert main([str(old_recipe(stages)), "-q"]) == 2
    err = capsys.readouterr().err
    assert f"error: {said}" in err, err
    assert "CHANGELOG.md, 0.2.0" in err and "Traceback" not in err
    results = tmp_path / "runs" / "results.jsonl"
    assert not results.exists() or results.read_text() == ""  # stopped in the first episode


def test_a_wrong_type_in_a_worker_process_stops_the_run_with_its_hint(old_recipe, tmp_path, capsys):
    assert main([str(old_recipe("planner: {type: spoken}", run="workers: 2")), "-q"]) == 2
    err = capsys.readouterr().err
    assert "error: planner 'spoken' (SpokenPlanner).decide() returned str" in err
    assert "hint: return a PlannerReply" in err and "CHANGELOG.md, 0.2.0" in err and "Traceback" not in err
    assert not (tmp_path / "runs" / "results.jsonl").exists()


def test_a_list_holding_a_wrong_item_names_the_item():
    checks = StageChecks({"task_decomposer": "mine"})
    with pytest.raises(StageContractError) as info:
        checks.returned("task_decomposer", object(), "decompose", [Subgoal("navigate", "Apple"), "pick up the apple"])
    assert "returned list holding a str at index 1" in info.value.message


def test_a_reply_is_passed_through_and_a_decision_reasoning_fills_an_empty_one():
    checks = StageChecks()
    reply = PlannerReply(Decision(kind="stop"), reasoning="done")
    assert checks.reply(object(), reply) is reply
    with pytest.warns(StageApiDeprecationWarning, match="PlannerReply"):
        legacy = Decision(kind="stop", reasoning="from the decision")
    assert checks.reply(object(), PlannerReply(legacy)).reasoning == "from the decision"


def test_the_deprecated_reasoning_is_no_part_of_the_decision_record():
    with pytest.warns(StageApiDeprecationWarning):
        legacy = Decision(kind="base_action", action="RotateLeft", reasoning="scanning")
    assert legacy == Decision(kind="base_action", action="RotateLeft")
    assert "reasoning" not in legacy.to_dict() and legacy.deprecated_reasoning == "scanning"
    assert Decision.from_dict(json.loads(json.dumps(legacy.to_dict()))) == legacy


def test_a_contract_error_keeps_its_hint_across_processes():
    again = pickle.loads(pickle.dumps(StageContractError("planner 'x' returned str", hint="see CHANGELOG.md")))
    assert isinstance(again, StageContractError) and isinstance(again, UserError)
    assert (again.message, again.hint) == ("planner 'x' returned str", "see CHANGELOG.md")
