"""The expert advises on a decomposition that is not the episode's own (a parser's).

The rules parser reads "put a clean sponge on the counter" as navigate/pickup DishSponge, while
the ground truth, whose sponge lies in a closed fridge, starts with navigate/open Fridge. The
environment finds each parsed subgoal's instance (:mod:`step_plugins.sapien_env.alignment`) and
the expert then drives on the parsed subgoals, from the real simulator's state.
"""

from __future__ import annotations

import pytest

from step_framework.types import SUBGOAL_INTERACTIONS, Action, Subgoal
from step_plugins.sapien_env.alignment import UNALIGNED, aligned_instances, aligned_prefix

#: What the rules parser makes of the clean-the-sponge episode (tests/plugins/planning checks the parser).
PARSED = [("navigate", "DishSponge", None), ("pickup", "DishSponge", None), ("navigate", "Sink", None),
          ("put", "DishSponge", "Sink"), ("toggle_on", "Faucet", None), ("toggle_off", "Faucet", None),
          ("pickup", "DishSponge", None), ("navigate", "CounterTop", None), ("put", "DishSponge", "CounterTop")]


def _subgoals(steps):
    return [Subgoal(a, t, r, text=f"parsed {a}") for a, t, r in steps]


@pytest.fixture()
def sponge(env, episodes):
    episode = next(e for e in episodes if e.task_type == "pick_clean_then_place_in_recep")
    steps = [(s.action, s.target, s.receptacle) for s in episode.subgoals]
    assert steps[:3] == [("navigate", "Fridge", None), ("open", "Fridge", None), ("pickup", "DishSponge", None)]
    env.reset(episode)
    return episode


def test_each_parsed_subgoal_gets_the_instance_the_ground_truth_acts_on(env, sponge):
    truth = [(s.action, s.target, s.receptacle) for s in sponge.subgoals]
    ids = sponge.info["task"]["subgoal_ids"]
    got = aligned_instances(env.sim.world, truth, ids, _subgoals(PARSED))
    by_step = dict(zip(truth, ids))
    sponge_id = by_step[("pickup", "DishSponge", None)]
    assert got[:2] == [sponge_id, sponge_id]  # the walk to the sponge heads for the one the truth picks up
    assert got[2:] == [by_step[("navigate", "Sink", None)], by_step[("put", "DishSponge", "Sink")],
                       by_step[("toggle_on", "Faucet", None)], by_step[("toggle_off", "Faucet", None)], sponge_id,
                       by_step[("navigate", "CounterTop", None)], by_step[("put", "DishSponge", "CounterTop")]]
    assert aligned_prefix(got) == len(PARSED)


def test_a_category_the_scene_lacks_ends_the_advice_from_there(env, sponge):
    present = {i.category for i in env.sim.world.layout.instances.values()}
    absent = next(c for c in env.vocabulary().categories if c not in present)
    parsed = _subgoals(PARSED[:2] + [("navigate", absent, None)] + PARSED[2:])
    assert env.expert_advice(2, subgoals=parsed).reason == UNALIGNED
    assert env.expert_advice(5, subgoals=parsed).reason == UNALIGNED
    # before it, the parsed subgoals are advised: the sponge lies in the closed fridge, where no
    # pose shows it (so the on-policy labeller hands the state to the search teacher)
    assert env.expert_advice(0, subgoals=parsed).reason == "no_path"


def test_the_own_subgoals_reworded_are_advised_as_the_own(env, sponge):
    reworded = [Subgoal(s.action, s.target, s.receptacle, text="other words") for s in sponge.subgoals]
    assert env.expert_advice(0, subgoals=reworded) == env.expert_advice(0)


def test_once_the_fridge_is_open_the_expert_solves_the_task_on_the_parsed_subgoals(env, sponge):
    recorded = [Action(a["name"], object_id=a["object_id"]) for a in sponge.info["expert_actions"]]
    opened = next(k for k, a in enumerate(recorded) if a.name == "OpenObject")
    for action in recorded[: opened + 1]:  # the search teacher's part: find the fridge and open it
        assert env.step(action).last_action_success
    parsed, index, taken = _subgoals(PARSED), 0, 0
    while index < len(parsed) and taken < 400:
        advice = env.expert_advice(index, subgoals=parsed)
        if advice.kind == "stop":
            index += 1
            continue
        assert advice.kind in ("move", "interaction"), (index, advice)
        observation = env.step(advice.action)
        assert observation.last_action_success, (advice, observation.last_action_message)
        taken += 1
        if advice.kind == "interaction" and SUBGOAL_INTERACTIONS.get(parsed[index].action) == advice.action.name:
            index += 1
    assert index == len(parsed) and env.goal_status(stopped=True).success
