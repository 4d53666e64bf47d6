"""The expert takes over from any state another policy left (the on-policy teacher's basis).

Each test puts the real simulator into a state the expert's own trajectory never passes
through — half-way to a target after a detour, a subgoal skipped, a stray object in hand, the
object put in the wrong place — and lets :meth:`SapienEnvironment.expert_advice` drive from
there, with the episode loop's rule for the current subgoal (a stop ends it; so does a
successful interaction of its verb). The task must be solved.
"""

from __future__ import annotations

import pytest

from step_framework.types import SUBGOAL_INTERACTIONS, Action
from step_plugins.sapien_env.vocabulary import OBJECT_RECEPTACLES


def drive(env, episode, index=0, limit=400):
    """Follow the expert's advice from subgoal ``index``; returns (success, the actions taken)."""
    subgoals, taken = episode.subgoals, []
    while index < len(subgoals) and len(taken) < limit:
        advice = env.expert_advice(index)
        if advice.kind == "stop":
            index += 1
            continue
        assert advice.kind != "none", (index, advice)
        observation = env.step(advice.action)
        assert observation.last_action_success, (advice, observation.last_action_message)
        taken.append(advice.action)
        if advice.kind == "interaction" and SUBGOAL_INTERACTIONS.get(subgoals[index].action) == advice.action.name:
            index += 1
    return env.goal_status(stopped=True).success, taken


def _moved(env) -> None:
    env.sim._dirty = True  # the world was changed by hand: render it again


def _first(episodes, task_type):
    return next(e for e in episodes if e.task_type == task_type)


@pytest.mark.parametrize("task_type", ["pick_heat_then_place_in_recep", "pick_two_obj_and_place", "objectnav"])
def test_advice_from_the_start_solves_the_task_in_no_more_steps_than_the_expert(env, episodes, task_type):
    episode = _first(episodes, task_type)
    env.reset(episode)
    solved, taken = drive(env, episode)
    assert solved and len(taken) <= episode.expert_length


def test_the_expert_takes_over_half_way_to_a_target_after_a_detour(env, episodes):
    episode = _first(episodes, "pick_and_place_simple")
    recorded = [Action(a["name"], object_id=a["object_id"]) for a in episode.info["expert_actions"]]
    first_interaction = next(k for k, a in enumerate(recorded) if a.is_interaction)
    env.reset(episode)
    for action in recorded[: first_interaction // 2]:  # half the walk to the first target
        env.step(action)
    for name in ("RotateLeft", "RotateLeft", "MoveAhead", "RotateRight"):  # then a learner's detour
        env.step(Action(name))
    solved, taken = drive(env, episode, index=0)
    assert solved


def test_a_skipped_pickup_is_done_before_the_put_it_was_skipped_for(env, episodes):
    episode = _first(episodes, "pick_and_place_simple")
    put = next(i for i, s in enumerate(episode.subgoals) if s.action == "put")
    env.reset(episode)  # the learner said stop at every subgoal up to the put: nothing done
    solved, taken = drive(env, episode, index=put)
    assert solved
    names = [a.name for a in taken if a.is_interaction]
    assert names.index("PickupObject") < names.index("PutObject")


def test_a_stray_object_in_hand_is_put_down_first(env, episodes):
    episode = _first(episodes, "pick_and_place_simple")
    env.reset(episode)
    world = env.sim.world
    task_object = episode.info["task"]["subgoal_ids"][1]
    category = world.inst(task_object).category
    stray = next(o for o in sorted(world.objects) if world.inst(o).category != category and not world.enclosed(o)
                 and OBJECT_RECEPTACLES.get(world.inst(o).category))
    assert world.pickup(stray).success
    _moved(env)
    solved, taken = drive(env, episode)
    assert solved and world.held != stray
    assert taken[[a.is_interaction for a in taken].index(True)].name == "PutObject"  # the stray goes first


def test_an_object_put_in_the_wrong_place_is_fetched_again(env, episodes):
    episode = _first(episodes, "pick_and_place_simple")
    ids = episode.info["task"]["subgoal_ids"]
    put = next(i for i, s in enumerate(episode.subgoals) if s.action == "put")
    env.reset(episode)
    world = env.sim.world
    obj, destination = ids[put - 2], ids[put]
    assert world.pickup(obj).success
    wrong = next(r for r in sorted(i.iid for i in world.layout.instances.values())
                 if r != destination and world.inst(r).category != world.inst(destination).category
                 and world.inst(r).category in OBJECT_RECEPTACLES[world.inst(obj).category]
                 and r not in world.objects and r not in world.is_open and world.free_slots(r, obj))
    assert world.put(wrong).success
    _moved(env)
    solved, taken = drive(env, episode, index=put)  # the learner believes it is at the put
    assert solved and world.receptacle_of(obj) != wrong
    assert [a.name for a in taken if a.is_interaction][:2] == ["PickupObject", "PutObject"]


def test_a_pickup_skipped_inside_a_fridge_closed_again_opens_the_fridge_first(env, episodes):
    episode = _first(episodes, "pick_cool_then_place_in_recep")
    ids = episode.info["task"]["subgoal_ids"]
    actions = [s.action for s in episode.subgoals]
    env.reset(episode)  # the object was cooled, then the learner left it in the fridge and closed it
    world = env.sim.world
    fridge = next(i for i in ids if world.inst(i).category == "Fridge")
    obj = ids[actions.index("pickup")]
    holder = world.receptacle_of(obj)
    was_open = world.is_open.get(holder)
    if was_open is not None:
        world.is_open[holder] = True
    assert world.pickup(obj).success
    if was_open is not None:
        world.is_open[holder] = was_open
    world.is_open[fridge] = True
    assert world.put(fridge).success
    world.is_open[fridge] = False
    world.apply_rules()
    _moved(env)
    last_navigate = len(actions) - 1 - actions[::-1].index("navigate")
    solved, taken = drive(env, episode, index=last_navigate)
    assert solved
    assert [a.name for a in taken if a.is_interaction][:2] == ["OpenObject", "PickupObject"]
