"""The step_lite planner in the loop: real SAPIEN episodes through step-run's runner."""

from __future__ import annotations

from pathlib import Path

import pytest

import dataclasses

import numpy as np

from step_framework.errors import UserError
from step_framework.runner import run_file
from step_framework.types import (
    Decision,
    EpisodeSpec,
    FailureCode,
    MapLabel,
    Marker,
    Observation,
    PlannerInput,
    Pose2D,
    RenderedMap,
    Subgoal,
)
from step_plugins.lite.params import StepLiteParams
from step_plugins.lite.planner import StepLitePlanner
from step_plugins.lite.weights import load, sha256

ROOT = Path(__file__).resolve().parents[3]
SMALL = ["environment.params.split=custom", "environment.params.seed_start=4242", "environment.params.episodes=1",
         "environment.params.rooms_max=2", "environment.params.task_types=[pick_and_place_simple]",
         "run.episodes=1", "run.max_steps=40"]


@pytest.mark.parametrize("weights", ["lite_weights", "lite_search_weights", "lite_containers_weights",
                                     "lite_navigate_weights", "lite_sight_weights"])
def test_the_full_recipe_runs_a_sapien_episode_with_trained_weights(weights, request, tmp_path):
    """The shipped kind of weights, weights with the where head, failure inputs and CoT
    conditioning, weights with every part, containers included, with the navigate choice, and
    weights that read what the view shows by depth (measured live from the episode's views)."""
    path = request.getfixturevalue(weights)
    outcome = run_file(ROOT / "recipes" / "full.yaml", [
        *SMALL, f"environment.params.episodes_dir={tmp_path / 'episodes'}", f"run.out_dir={tmp_path / 'run'}",
        f"planner.params.weights={path}", f"planner.params.sha256={sha256(path)}"],
        show_progress=False)
    [result] = outcome.results
    assert result.error is None, result.error
    assert result.planner_calls > 0 and result.planner_latency_ms > 0


def test_a_failure_and_the_outcomes_so_far_reach_the_network_in_the_planner(lite_search_weights):
    planner = StepLitePlanner(load(lite_search_weights), StepLiteParams(weights=str(lite_search_weights)))
    walk = Decision(kind="marker", marker_id=3)
    pi = dataclasses.replace(_input(Subgoal("navigate", "Bowl")), history=[walk])
    planner.decide(pi)
    failed = dataclasses.replace(pi, history=[walk, walk], failure=FailureCode.UNREACHABLE)
    reply = planner.decide(failed)
    encoded = planner.encode(failed, planner._outcomes.update(failed))
    from step_plugins.lite.features import FAILURES, OUTCOMES

    assert FAILURES[int(encoded.failure[0])] == "unreachable"
    assert [OUTCOMES[i] for i in encoded.outcomes[-2:]] == ["ok", "unreachable"]
    assert ", look " in reply.reasoning  # the where head's answer is in the reasoning


def test_weights_whose_hash_differs_are_refused_naming_the_field(lite_weights):
    with pytest.raises(UserError, match="planner.params.weights.*SHA-256"):
        load(lite_weights, "0" * 64)


def test_a_file_that_is_not_step_lite_weights_is_refused(tmp_path):
    bogus = tmp_path / "w.safetensors"
    bogus.write_bytes(b"not safetensors")
    with pytest.raises(UserError, match="not a STEP-lite weights file"):
        load(bogus)
    with pytest.raises(UserError, match="no STEP-lite weights"):
        load(tmp_path / "missing.safetensors")


def _input(subgoal: Subgoal) -> PlannerInput:
    rng = np.random.default_rng(5)
    view = rng.integers(0, 256, (12, 16, 3), dtype=np.uint8).repeat(20, 0).repeat(20, 1)
    world = rng.integers(0, 256, (24, 32, 3), dtype=np.uint8).repeat(20, 0).repeat(20, 1)[:, :630]
    episode = EpisodeSpec("e", "pick_and_place_simple", "Put a bowl in the sink.", (subgoal,))
    return PlannerInput(
        instruction=episode.instruction, episode=episode, subgoal=subgoal, subgoals=(subgoal,),
        observation=Observation(view, np.ones((240, 320), np.float32), np.eye(3), np.eye(4), Pose2D(1.0, 1.0, 90.0)),
        prompted_view=view, markers={i: Marker(i, (25.0 * i, 200.0), (1.0 + 0.1 * i, 1.2, 0.0)) for i in range(1, 9)},
        rendered_map=RenderedMap(world, [MapLabel("Bowl", (250.0, 120.0), (250.0, 110.0), (0, 0, 1, 1), (1.5, 2.0))],
                                 np.array([[40.0, 0.0, 200.0], [0.0, -40.0, 280.0], [0.0, 0.0, 1.0]])),
    )


@pytest.mark.parametrize(
    ("failed", "masked_choice", "masked_rows"),
    [(Decision(kind="marker", marker_id=3), None, [2]), (Decision(kind="interaction", action="PickupObject", target="Bowl"),
     "interact", []), (Decision(kind="base_action", action="MoveAhead"), "MoveAhead", [])],
)
def test_the_decision_that_just_failed_is_ruled_out_at_the_next_call(lite_weights, failed, masked_choice, masked_rows):
    import torch

    from step_plugins.lite.features import CHOICES

    planner = StepLitePlanner(load(lite_weights), StepLiteParams(weights=str(lite_weights)))
    pi = dataclasses.replace(_input(Subgoal("pickup", "Bowl")), history=[failed], failure=FailureCode.BLOCKED)
    encoded = planner.encode(pi)
    assert planner.model.config.choices == 8  # a model without containers
    kind, scores = torch.zeros(8), torch.where(torch.from_numpy(encoded.marker_ids) >= 0, 0.0, float("-inf"))
    note = planner._mask_failed(pi, encoded, kind, scores)
    assert "failed here" in note
    assert [CHOICES[i] for i in torch.nonzero(torch.isinf(kind)).flatten().tolist()] == ([masked_choice] if masked_choice else [])
    assert torch.nonzero(torch.isinf(scores[:8])).flatten().tolist() == masked_rows
    assert planner._mask_failed(dataclasses.replace(pi, failure=None), encoded, kind.clone(), scores.clone()) == ""


def test_failed_decisions_add_up_until_one_works(lite_weights):
    """Two markers that fail one after the other are both ruled out (no swapping between them)."""
    import torch

    planner = StepLitePlanner(load(lite_weights), StepLiteParams(weights=str(lite_weights)))
    pi = _input(Subgoal("navigate", "Bowl"))
    encoded = planner.encode(pi)
    fresh = lambda: (torch.zeros(8), torch.where(torch.from_numpy(encoded.marker_ids) >= 0, 0.0, float("-inf")))  # noqa: E731
    for marker_id in (2, 5):
        kind, scores = fresh()
        planner._mask_failed(dataclasses.replace(pi, history=[Decision(kind="marker", marker_id=marker_id)],
                                                 failure=FailureCode.UNREACHABLE), encoded, kind, scores)
    assert torch.nonzero(torch.isinf(scores[:8])).flatten().tolist() == [1, 4]
    kind, scores = fresh()
    planner._mask_failed(dataclasses.replace(pi, history=[Decision(kind="base_action", action="RotateLeft")]),
                         encoded, kind, scores)
    assert not torch.isinf(scores[:8]).any()  # a decision worked: the slate is clean


def test_a_failed_only_marker_rules_out_walking_to_markers(lite_weights):
    import torch

    from step_plugins.lite.features import MARKER

    planner = StepLitePlanner(load(lite_weights), StepLiteParams(weights=str(lite_weights)))
    pi = _input(Subgoal("navigate", "Bowl"))
    pi = dataclasses.replace(pi, markers={4: pi.markers[4]}, history=[Decision(kind="marker", marker_id=4)],
                             failure=FailureCode.UNREACHABLE)
    reply = planner.decide(pi)
    assert reply.decision.kind != "marker" and "failed here" in reply.reasoning
    encoded = planner.encode(pi)
    kind, scores = torch.zeros(8), torch.where(torch.from_numpy(encoded.marker_ids) >= 0, 0.0, float("-inf"))
    planner._mask_failed(pi, encoded, kind, scores)
    assert torch.isinf(kind[MARKER])


def test_draws_at_a_temperature_repeat_with_the_episode_seed(lite_weights):
    params = StepLiteParams(weights=str(lite_weights), temperature=2.0)
    pi = _input(Subgoal("navigate", "Bowl"))
    runs = []
    for _ in range(2):
        planner = StepLitePlanner(load(lite_weights), params)
        planner.reset(pi.episode)
        runs.append([planner.decide(pi).decision for _ in range(12)])
    assert runs[0] == runs[1] and len({d.describe() for d in runs[0]}) > 1


@pytest.mark.parametrize(("subgoal", "target"), [
    (Subgoal("put", "Bowl", "Sink"), "Sink"), (Subgoal("put", "Bowl"), "Bowl"), (Subgoal("pickup", "Bowl"), "Bowl"),
])
def test_the_interaction_aims_where_the_subgoal_aims(subgoal, target):
    from step_plugins.lite.features import INTERACT

    decision = StepLitePlanner._decision(INTERACT, -1, None, _input(subgoal), "PutObject")
    assert decision == Decision(kind="interaction", action="PutObject", target=target) and target == subgoal.aimed_at


class _Reworded(Decision):
    """The same decision, described in other words (the prompt shows them; features must not read them)."""

    def describe(self) -> str:
        return "something else entirely"


def test_the_live_encoding_reads_the_history_records_not_their_text():
    from step_plugins.lite.features import Categories
    from step_plugins.lite.planner import encode_input

    history = [Decision(kind="marker", marker_id=3), Decision(kind="base_action", action="RotateLeft")]
    plain = _input(Subgoal("pickup", "Bowl"))
    plain = dataclasses.replace(plain, history=history)
    reworded = dataclasses.replace(plain, history=[_Reworded(**dataclasses.asdict(d)) for d in history])
    categories, prompt = Categories(["Bowl"]), StepLiteParams().prompt
    a, b = encode_input(plain, categories, prompt), encode_input(reworded, categories, prompt)
    assert a.history[-2:].tolist() == [1, 3] and np.array_equal(a.history, b.history)


def test_a_network_that_reads_visits_sees_its_own_earlier_calls_and_a_new_episode_starts_afresh():
    import torch

    from step_plugins.lite.model import LiteConfig, StepLite

    seen = []
    torch.manual_seed(0)
    model = StepLite(LiteConfig(categories=["Bowl", "Sink"], width=8, hidden=16, visits=True)).eval()
    model.register_forward_pre_hook(lambda _, args: seen.append((args[0]["visits_here"].item(),
                                                                  args[0]["visits"][0, :8].tolist())))
    planner = StepLitePlanner(model, StepLiteParams())
    pi = _input(Subgoal("navigate", "Bowl"))  # the agent at (1, 1); markers 1-7 within 0.75 m of it, 8 not
    for _ in range(3):
        planner.decide(pi)
    planner.reset(EpisodeSpec("e2", "pick_and_place_simple", "Put a bowl in the sink.").public())
    planner.decide(pi)
    assert [here for here, _ in seen] == pytest.approx([0.0, np.log1p(1), np.log1p(2), 0.0])
    assert seen[2][1] == pytest.approx([np.log1p(2)] * 7 + [0.0])


def _container_planner(choice: str = "open", prefer: tuple[str, ...] = ("Sink", "Fridge"), **params) -> StepLitePlanner:
    """A tiny network with the containers part that always wants ``choice``, and of the categories
    ``prefer`` (likeliest first) before the others."""
    import torch

    from step_plugins.lite.features import CHOICES, Categories
    from step_plugins.lite.model import LiteConfig, StepLite

    torch.manual_seed(0)
    categories = ["Bowl", "Fridge", "Sink"]
    model = StepLite(LiteConfig(categories=categories, width=8, hidden=16, containers=True)).eval()
    with torch.no_grad():
        for head in (model.kind, model.container):
            head.weight.zero_()
            head.bias.zero_()
        model.kind.bias[CHOICES.index(choice)] = 50.0
        model.kind.bias[CHOICES.index("MoveAhead")] = 25.0  # the next best
        vocabulary = Categories(categories)
        for rank, name in enumerate(prefer):
            model.container.bias[vocabulary.index(name)] = 10.0 - rank
    openable = params.pop("openable", None)
    params.setdefault("avoid_repeats", False)  # the tests ask one planner about several inputs at one pose
    return StepLitePlanner(model, StepLiteParams(**params), openable)


def _seen(subgoal: Subgoal = Subgoal("navigate", "Bowl"), **pixels: int) -> PlannerInput:
    """The planner input whose segmentation shows each named category on that many pixels."""
    from step_framework.types import Segmentation

    names = ("Floor", "Bowl", "Fridge", "Sink")
    ids = np.full((240, 320), -1, dtype=np.int32)
    ids[200:, :] = 0
    flat = ids.reshape(-1)
    start = 0
    for name, n in pixels.items():
        flat[start:start + n] = names.index(name)
        start += n
    return dataclasses.replace(_input(subgoal), segmentation=Segmentation(ids, names, ids == 0))


def test_open_and_close_are_ruled_out_without_a_category_in_view():
    planner = _container_planner()
    for pi in (_input(Subgoal("navigate", "Bowl")), _seen(Fridge=7, Sink=3), _seen(Floor=500, Bowl=0)):
        reply = planner.decide(pi)
        assert reply.decision == Decision(kind="base_action", action="MoveAhead"), reply.reasoning
    reply = _container_planner(min_container_pixels=200).decide(_seen(Fridge=150))
    assert reply.decision.kind == "base_action"


@pytest.mark.parametrize(("choice", "action"), [("open", "OpenObject"), ("close", "CloseObject")])
def test_a_container_in_view_is_opened_or_closed_by_its_category(choice, action):
    """The network prefers the Sink, which shows too few pixels: it opens the Fridge, in view."""
    reply = _container_planner(choice).decide(_seen(Fridge=40, Sink=3))
    assert reply.decision == Decision(kind="interaction", action=action, target="Fridge")
    assert f"{choice} Fridge p=" in reply.reasoning
    reply = _container_planner(choice).decide(_seen(Fridge=40, Sink=8))
    assert reply.decision == Decision(kind="interaction", action=action, target="Sink")
    reply = _container_planner(choice, openable=frozenset({"Fridge"})).decide(_seen(Fridge=40, Sink=8))
    assert reply.decision == Decision(kind="interaction", action=action, target="Fridge")  # a sink does not open


def test_a_container_beyond_reach_is_not_opened():
    seen = _seen(Fridge=40)
    far = dataclasses.replace(seen, observation=dataclasses.replace(seen.observation, depth=np.full((240, 320), 3.0,
                                                                                                 np.float32)))
    assert _container_planner().decide(far).decision.kind == "base_action"
    assert _container_planner(container_reach_m=None).decide(far).decision == Decision(
        kind="interaction", action="OpenObject", target="Fridge")


def test_a_failed_opening_rules_out_its_category_and_a_failed_subgoal_interaction_only_interact():
    import torch

    from step_plugins.lite.features import CHOICES

    failed_open = Decision(kind="interaction", action="OpenObject", target="Sink")
    pi = dataclasses.replace(_seen(Fridge=40, Sink=40), history=[failed_open], failure=FailureCode.NOT_INTERACTABLE)
    reply = _container_planner().decide(pi)
    assert reply.decision == Decision(kind="interaction", action="OpenObject", target="Fridge")
    assert "failed here" in reply.reasoning

    def masked(planner: StepLitePlanner, pi: PlannerInput) -> list[str]:
        encoded = planner.encode(pi)
        kind = torch.zeros(planner.model.config.choices)
        scores = torch.where(torch.from_numpy(encoded.marker_ids) >= 0, 0.0, float("-inf"))
        containers = planner._containers_in_view(planner._pixels_in_reach(pi), torch.zeros(4))
        planner._mask_failed(pi, encoded, kind, scores, containers)
        return [CHOICES[i] for i in torch.nonzero(torch.isinf(kind)).flatten().tolist()]

    only_sink = dataclasses.replace(pi, segmentation=_seen(Sink=40).segmentation)
    assert masked(_container_planner(), only_sink) == ["open"]  # closing the Sink is still allowed
    pickup = Subgoal("pickup", "Bowl")
    failed_pickup = dataclasses.replace(_seen(pickup, Fridge=40), history=[Decision(kind="interaction", action="PickupObject",
                                                                                    target="Bowl")],
                                        failure=FailureCode.NOT_INTERACTABLE)
    assert masked(_container_planner(), failed_pickup) == ["interact"]
    own = Subgoal("open", "Fridge")  # the subgoal's own opening: interact, and that category, are ruled out
    failed_own = dataclasses.replace(_seen(own, Fridge=40), history=[Decision(kind="interaction", action="OpenObject",
                                                                              target="Fridge")],
                                     failure=FailureCode.NOT_INTERACTABLE)
    assert masked(_container_planner(), failed_own) == ["interact", "open"]


def _navigate_planner(prefer: tuple[str, ...] = ("Sink", "Fridge")) -> StepLitePlanner:
    """A tiny network with the navigate part that always wants to walk, to the categories
    ``prefer`` (likeliest first) before the others; MoveAhead is its next best choice."""
    import torch

    from step_plugins.lite.features import CHOICES, Categories
    from step_plugins.lite.model import LiteConfig, StepLite

    torch.manual_seed(0)
    categories = ["Bowl", "Fridge", "Sink"]
    model = StepLite(LiteConfig(categories=categories, width=8, hidden=16, containers=True, navigate=True)).eval()
    with torch.no_grad():
        for head in (model.kind, model.destination):
            head.weight.zero_()
            head.bias.zero_()
        model.kind.bias[CHOICES.index("navigate")] = 50.0
        model.kind.bias[CHOICES.index("MoveAhead")] = 25.0
        vocabulary = Categories(categories)
        for rank, name in enumerate(prefer):
            model.destination.bias[vocabulary.index(name)] = 10.0 - rank
    return StepLitePlanner(model, StepLiteParams(avoid_repeats=False))  # several inputs at one pose


def _mapped(*names: str, history: list[Decision] = (), failure: FailureCode | None = None) -> PlannerInput:
    """The planner input whose semantic map shows each of ``names`` on one cell."""
    from step_framework.types import SemanticMap

    channels = ("Bowl", "Fridge", "Sink", "Cup")
    grid = np.zeros((2 + len(channels), 40, 40), dtype=np.uint8)
    for i, name in enumerate(names):
        grid[2 + channels.index(name), 10 + i, 20] = 1
    semantic_map = SemanticMap(grid, channels, 0.05, (0.0, 0.0), Pose2D(1.0, 1.0, 90.0))
    return dataclasses.replace(_input(Subgoal("navigate", "Bowl")), semantic_map=semantic_map, history=list(history),
                               failure=failure)


def test_navigate_walks_only_to_a_category_the_map_shows():
    planner = _navigate_planner()
    assert planner.decide(_mapped("Fridge", "Sink")).decision == Decision(kind="navigate", target="Sink")
    reply = planner.decide(_mapped("Fridge", "Cup"))  # the Sink is not mapped; the Cup is not in the vocabulary
    assert reply.decision == Decision(kind="navigate", target="Fridge") and "navigate Fridge p=" in reply.reasoning
    for seen in (_mapped("Cup"), _input(Subgoal("navigate", "Bowl"))):  # nothing to walk to: no semantic map, or none named
        assert planner.decide(seen).decision == Decision(kind="base_action", action="MoveAhead")


def test_navigate_does_not_walk_again_to_where_it_just_walked_and_a_failed_walk_is_ruled_out():
    planner = _navigate_planner()
    planner.params = planner.params.model_copy(update={"walk_once": False})  # these two rules alone
    walked = Decision(kind="navigate", target="Sink")
    assert planner.decide(_mapped("Fridge", "Sink", history=[walked])).decision == Decision(kind="navigate", target="Fridge")
    assert planner.decide(_mapped("Sink", history=[walked, Decision(kind="marker", marker_id=2)])).decision == walked
    turned = Decision(kind="base_action", action="RotateLeft")
    planner.decide(_mapped("Fridge", "Sink", history=[walked], failure=FailureCode.UNREACHABLE))
    # the walk failed, then a turn: the Sink stays ruled out until a decision works
    reply = planner.decide(_mapped("Fridge", "Sink", history=[walked, turned], failure=FailureCode.BLOCKED))
    assert reply.decision == Decision(kind="navigate", target="Fridge") and "failed here" in reply.reasoning



def test_with_walk_once_no_category_is_walked_to_twice_for_one_subgoal_and_a_new_subgoal_may_again():
    planner = _navigate_planner()
    marker = Decision(kind="marker", marker_id=2)
    assert planner.decide(_mapped("Fridge", "Sink")).decision == Decision(kind="navigate", target="Sink")
    assert planner.decide(_mapped("Fridge", "Sink", history=[marker])).decision == Decision(kind="navigate", target="Fridge")
    both = _mapped("Fridge", "Sink", history=[marker, marker])
    assert planner.decide(both).decision == Decision(kind="base_action", action="MoveAhead")  # both walked to
    next_subgoal = dataclasses.replace(both, subgoal_index=1)
    assert planner.decide(next_subgoal).decision == Decision(kind="navigate", target="Sink")
    free = _navigate_planner()
    free.params = free.params.model_copy(update={"walk_once": False})
    free.decide(_mapped("Fridge", "Sink"))
    assert free.decide(_mapped("Fridge", "Sink", history=[marker])).decision == Decision(kind="navigate", target="Sink")


def test_back_in_a_state_the_planner_takes_a_decision_it_did_not_take_there(lite_weights):
    """The same input twice: argmax repeats itself; with ``avoid_repeats`` (the default) each call
    from the state takes a new decision; another state or subgoal starts with nothing ruled out."""
    pi = _input(Subgoal("navigate", "Bowl"))
    plain = StepLitePlanner(load(lite_weights), StepLiteParams(weights=str(lite_weights), avoid_repeats=False))
    assert plain.decide(pi).decision == plain.decide(pi).decision
    planner = StepLitePlanner(load(lite_weights), StepLiteParams(weights=str(lite_weights)))  # the default
    replies = [planner.decide(pi) for _ in range(6)]
    decisions = [reply.decision for reply in replies]
    assert len(set(decisions)) == 6 and decisions[0] == plain.decide(pi).decision
    assert "taken here before" not in replies[0].reasoning and "taken here before" in replies[1].reasoning
    moved = dataclasses.replace(pi, observation=dataclasses.replace(pi.observation, pose=Pose2D(1.25, 1.0, 90.0)))
    assert planner.decide(moved).decision == decisions[0]  # another state: nothing ruled out
    next_subgoal = dataclasses.replace(pi, subgoal_index=1)
    assert planner.decide(next_subgoal).decision == decisions[0]  # a new subgoal starts afresh


def test_when_every_decision_was_taken_in_a_state_the_round_starts_afresh(lite_weights):
    pi = _input(Subgoal("navigate", "Bowl"))
    pi = dataclasses.replace(pi, markers={4: pi.markers[4]})
    planner = StepLitePlanner(load(lite_weights), StepLiteParams(weights=str(lite_weights)))
    first = [planner.decide(pi).decision for _ in range(8)]
    choices = len(set(first))
    assert choices < 8  # the marker, the base actions and stop (no interaction: a navigate subgoal)
    assert first[choices] == first[0] and first[choices:] == first[:8 - choices]


def test_with_interact_in_reach_the_subgoals_interaction_waits_for_its_object_in_reach():
    """A network that always wants to interact: it picks the Bowl up only once the segmentation
    shows a bowl within reach; else its next best choice. Without a segmentation it cannot tell."""
    pickup = Subgoal("pickup", "Bowl")
    planner = _container_planner("interact", interact_in_reach=True)
    act = Decision(kind="interaction", action="PickupObject", target="Bowl")
    assert planner.decide(_seen(pickup, Bowl=40)).decision == act
    assert planner.decide(_seen(pickup, Bowl=7, Fridge=40)).decision == Decision(kind="base_action", action="MoveAhead")
    seen = _seen(pickup, Bowl=40)
    far = dataclasses.replace(seen, observation=dataclasses.replace(seen.observation, depth=np.full((240, 320), 3.0,
                                                                                                 np.float32)))
    assert planner.decide(far).decision == Decision(kind="base_action", action="MoveAhead")
    assert planner.decide(_input(pickup)).decision == act
    assert _container_planner("interact").decide(far).decision == act  # the rule is off by default


def test_with_remember_openings_a_container_it_opened_is_not_opened_again():
    """The network prefers the Sink: it opens it, then (the Sink shown open) the Fridge; without
    the rule it opens the Sink again."""
    sink = Decision(kind="interaction", action="OpenObject", target="Sink")
    first, after = _seen(Fridge=40, Sink=40), dataclasses.replace(_seen(Fridge=40, Sink=40), history=[sink])
    for remember, then in ((True, "Fridge"), (False, "Sink")):
        planner = _container_planner("open", remember_openings=remember)
        assert planner.decide(first).decision == sink
        assert planner.decide(after).decision == Decision(kind="interaction", action="OpenObject", target=then)


def _reading(key: str, lite_weights, force: int | None = None, **parts: bool) -> tuple[StepLitePlanner, list]:
    """A planner whose network (the test weights' vocabulary, untrained, with ``parts``) records
    the input ``key`` of every call (its first value; the whole row of a vector input), and that
    list; ``force``: a choice the network's kind head picks at every call."""
    import torch

    from step_plugins.lite.model import LiteConfig, StepLite

    torch.manual_seed(0)
    network = StepLite(LiteConfig(categories=load(lite_weights).config.categories, width=8, hidden=16, **parts)).eval()
    seen: list[int] = []

    class Spy:
        config = network.config

        def __call__(self, batch, *args):
            row = batch[key][0]
            seen.append(int(row[0]) if row.dim() == 1 else row.tolist())
            out = network(batch, *args)
            if force is not None:
                out["kind"][:, force] = 1e9
            return out

    planner = StepLitePlanner(network, StepLiteParams(weights=str(lite_weights)))
    planner.model = Spy()
    return planner, seen


def test_the_network_reads_how_many_decisions_its_subgoal_has_had(lite_weights):
    """The age input counts this episode's calls for the current subgoal before this one; a new
    subgoal and a new episode start at 0; a network without the part is given nothing."""
    from types import SimpleNamespace

    planner, ages = _reading("age", lite_weights, subgoal_age=True)
    pi = _input(Subgoal("navigate", "Bowl"))
    for _ in range(5):
        planner.decide(pi)
    planner.decide(dataclasses.replace(pi, subgoal_index=1))
    planner.decide(dataclasses.replace(pi, subgoal_index=1))
    planner.reset(SimpleNamespace(seed=0))
    planner.decide(dataclasses.replace(pi, subgoal_index=1))
    assert ages == [0, 1, 2, 2, 3, 0, 1, 0]  # subgoal_age buckets of 0, 1, 2, 3, 4; then 0, 1; then 0
    blind, given = _reading("age", lite_weights, search_age=True)
    for _ in range(3):
        blind.decide(pi)
    assert given == [0, 0, 0]


def test_the_network_reads_how_long_its_subgoal_has_searched_for_an_object_it_does_not_know(lite_weights):
    """The search input counts the subgoal's calls while its object was neither labelled on the
    map nor in view, and is nothing (0) at a call where it is known, or for a network without it."""
    planner, searches = _reading("unknown_for", lite_weights, search_age=True)
    unknown = _input(Subgoal("navigate", "Sink"))  # the map labels only a Bowl; no segmentation
    known = dataclasses.replace(unknown, rendered_map=dataclasses.replace(
        unknown.rendered_map, labels=[dataclasses.replace(unknown.rendered_map.labels[0], category="Sink")]))
    for pi in (unknown, unknown, known, unknown, unknown):
        planner.decide(pi)
    planner.decide(dataclasses.replace(unknown, subgoal_index=1))
    assert searches == [1, 2, 0, 3, 3, 1]  # search_age of 0, 1; known; 2, 3; a new subgoal: 0
    blind, given = _reading("unknown_for", lite_weights, subgoal_age=True)
    blind.decide(unknown)
    assert given == [0]


def test_the_network_reads_what_its_subgoal_walked_to_before(lite_weights):
    """The memory input holds the categories the planner walked to (and opened) for the current
    subgoal before this call; a new subgoal starts afresh; a network without the part is given
    nothing."""
    from step_plugins.lite.features import NAVIGATE, Categories

    planner, memories = _reading("subgoal_memory", lite_weights, force=NAVIGATE, memory=True, containers=True,
                                 navigate=True)
    pi = _mapped("Bowl")  # the test weights' vocabulary
    replies = [planner.decide(pi), planner.decide(pi), planner.decide(dataclasses.replace(pi, subgoal_index=1))]
    bowl = Categories(planner.model.config.categories).index("Bowl")
    assert replies[0].decision == Decision(kind="navigate", target="Bowl")
    walked = [[i for i, v in enumerate(m[0]) if v] for m in memories]
    assert walked == [[], [bowl], []] and not any(any(m[1]) for m in memories)
    assert replies[1].decision.kind != "navigate"  # walk_once: the Bowl was walked to for this subgoal
    blind, given = _reading("subgoal_memory", lite_weights, force=NAVIGATE, containers=True, navigate=True)
    blind.decide(pi)
    blind.decide(pi)
    assert not any(any(row) for m in given for row in m)


def test_without_a_subgoal_the_planner_stops_unless_told_to_decide(lite_weights):
    """A breakdown that gives no subgoal (an instruction the rules cannot parse) leaves the network
    nothing it was trained for: the planner stops at once instead of wandering to the step limit."""
    pi = dataclasses.replace(_input(Subgoal("navigate", "Bowl")), subgoal=None, subgoals=())
    planner = StepLitePlanner(load(lite_weights), StepLiteParams(weights=str(lite_weights)))
    reply = planner.decide(pi)
    assert reply.decision == Decision(kind="stop") and "no subgoal" in reply.reasoning
    free = StepLitePlanner(load(lite_weights), StepLiteParams(weights=str(lite_weights), stop_without_subgoal=False))
    assert "target known" in free.decide(pi).reasoning  # the network decided


def _bowls(subgoals: tuple[Subgoal, ...], index: int, *columns: int, **changes) -> PlannerInput:
    """The planner input at ``subgoals[index]`` whose segmentation shows a Bowl instance at each of
    ``columns`` (pixels u..u+2 of rows 10-12; the test camera puts them at world x ≈ u + 1)."""
    from step_framework.types import Segmentation

    names = ("Floor", "Bowl", "Sink")
    ids = np.full((240, 320), -1, dtype=np.int32)
    instances = np.zeros((240, 320), dtype=np.int32)
    ids[200:, :] = 0
    for n, u in enumerate(columns, start=1):
        ids[10:13, u:u + 3] = 1
        instances[10:13, u:u + 3] = n
    pi = dataclasses.replace(_input(subgoals[index]), subgoals=subgoals, subgoal_index=index,
                             segmentation=Segmentation(ids, names, ids == 0, instance_ids=instances))
    return dataclasses.replace(pi, **changes)


def test_with_fetch_another_the_pickup_neither_takes_back_what_it_put_down_nor_stops_there():
    """A network that always wants the subgoal's interaction: it puts the Bowl by the Sink (the
    Bowl at u = 10 is then in view), and fetching another Bowl it picks up only the one at u = 100."""
    put, walk, pickup = Subgoal("put", "Bowl", "Sink"), Subgoal("navigate", "Bowl"), Subgoal("pickup", "Bowl")
    plan = (put, walk, pickup)
    for fetch, expect in ((True, "MoveAhead"), (False, "PickupObject")):
        planner = _container_planner("interact", fetch_another=fetch)
        holding = _bowls(plan, 0)
        holding = dataclasses.replace(holding, observation=dataclasses.replace(holding.observation, held_object="Bowl"))
        done = planner.decide(holding).decision
        assert done == Decision(kind="interaction", action="PutObject", target="Sink")
        planner.decide(_bowls(plan, 0, 10, history=[done]))  # the put went fine: the Bowl at u = 10 is the agent's
        only_mine = planner.decide(_bowls(plan, 2, 10, history=[done]))
        assert (only_mine.decision.action or "") == expect, only_mine.reasoning
        if fetch:
            assert "not the Bowl it put down" in only_mine.reasoning
            other = planner.decide(_bowls(plan, 2, 10, 100, history=[done])).decision
            assert other.action == "PickupObject" and other.target_pixel is not None and other.target_pixel[0] >= 100
    stopping = _container_planner("stop", fetch_another=True)
    stopping._placed._places["Bowl"] = [(11.0, 11.0)]
    assert stopping.decide(_bowls(plan, 1, 10)).decision.kind != "stop"
    assert stopping.decide(_bowls(plan, 1, 10, 100)).decision.kind == "stop"
    stopping.reset(EpisodeSpec("e2", "pick_two_obj_and_place", "Put two bowls in the sink.").public())
    assert stopping.decide(_bowls(plan, 1, 10)).decision.kind == "stop"  # a new episode: nothing put down yet


def test_with_marginal_choices_an_opening_weighs_only_the_categories_left_to_it():
    """The network wants to open (a little more than to move ahead), the Sink most: with the Sink
    out of view only the Fridge's share of the container head is left (about a quarter), and moving
    ahead wins; with the Sink in view, or without the rule, it opens."""
    import torch

    from step_plugins.lite.features import CHOICES

    for marginal, sink_pixels, expect in ((True, 3, "MoveAhead"), (True, 40, "OpenObject"), (False, 3, "OpenObject")):
        planner = _container_planner("open", marginal_choices=marginal)
        with torch.no_grad():
            planner.model.kind.bias[CHOICES.index("open")] = 26.0
        reply = planner.decide(_seen(Fridge=40, Sink=sink_pixels))
        assert (reply.decision.action or "") == expect, (marginal, sink_pixels, reply.reasoning)


def test_the_planner_measures_what_its_view_shows_by_depth_as_the_data_engine_does(lite_sight_weights, lite_weights):
    """The live ``sight`` input is :func:`~step_plugins.data.sight.sight_at` of the planner input,
    the function whose output the data engine stores as ``meta.sight``."""
    from step_framework.types import Segmentation
    from step_plugins.data.sight import sight_at
    from step_plugins.lite.features import sight_features

    ids = np.zeros((240, 320), dtype=np.int32)
    ids[100:140, 150:190] = 1
    depth = np.full((240, 320), 4.0, np.float32)
    depth[100:140, 150:190] = 1.0
    k = np.array([[160.0, 0, 159.5], [0, 160.0, 119.5], [0, 0, 1]])
    c2w = np.eye(4)
    c2w[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)
    c2w[:3, 3] = (1.0, 1.0, 1.5)
    near = _input(Subgoal("pickup", "Bowl"))
    near = dataclasses.replace(near, segmentation=Segmentation(ids, ("Floor", "Bowl"), ids == 0),
                               observation=dataclasses.replace(near.observation, depth=depth, intrinsics=k,
                                                               camera_to_world=c2w))
    planner = StepLitePlanner(load(lite_sight_weights), StepLiteParams(weights=str(lite_sight_weights)))
    encoded = planner.encode(near)
    seen = sight_at(near)
    assert seen is not None and "Bowl" in seen.objects
    assert np.array_equal(encoded.sight, sight_features(seen, "Bowl", None))
    assert encoded.sight[0] == 1 and encoded.sight[1] == 1 and encoded.sight[2] == 1  # measured, seen, in reach
    assert planner.encode(_input(Subgoal("pickup", "Bowl"))).sight.sum() == 0  # no segmentation: not measured
    plain = StepLitePlanner(load(lite_weights), StepLiteParams(weights=str(lite_weights)))
    assert plain.encode(near).sight.sum() == 0  # a network that does not read it is spared the measuring


def _bowl_ahead(subgoals: tuple[Subgoal, ...], index: int, depth_m: float | None) -> PlannerInput:
    """The planner input at ``subgoals[index]`` whose camera (1.5 m up, level) sees a Bowl straight
    ahead ``depth_m`` away (None: no Bowl in view)."""
    from step_framework.types import Segmentation

    ids = np.zeros((240, 320), dtype=np.int32)
    depth = np.full((240, 320), 4.0, np.float32)
    if depth_m is not None:
        ids[100:140, 150:190] = 1
        depth[100:140, 150:190] = depth_m
    k = np.array([[160.0, 0, 159.5], [0, 160.0, 119.5], [0, 0, 1]])
    c2w = np.eye(4)
    c2w[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)
    c2w[:3, 3] = (1.0, 1.0, 1.5)
    pi = _input(subgoals[index])
    return dataclasses.replace(pi, subgoals=subgoals, subgoal_index=index,
                               segmentation=Segmentation(ids, ("Floor", "Bowl"), ids == 0),
                               observation=dataclasses.replace(pi.observation, depth=depth, intrinsics=k,
                                                               camera_to_world=c2w))


def test_with_final_stop_m_a_navigate_that_ends_the_plan_stops_only_with_its_target_that_near():
    """A network that always wants to stop: on the plan's last subgoal, a navigate (ObjectNav),
    it stops with the Bowl in view 0.8 m away, and walks on with it 2 m away or out of view; a
    navigate that another subgoal follows stops anyway, and without the rule every one stops."""
    walk = (Subgoal("navigate", "Bowl"),)
    then_pickup = (Subgoal("navigate", "Bowl"), Subgoal("pickup", "Bowl"))
    for rule in (1.0, None):
        planner = _container_planner("stop", final_stop_m=rule)
        near, far, unseen = (planner.decide(_bowl_ahead(walk, 0, d)) for d in (0.8, 2.0, None))
        assert near.decision.kind == "stop"
        for reply in (far, unseen):
            if rule is None:
                assert reply.decision.kind == "stop"
            else:
                assert reply.decision == Decision(kind="base_action", action="MoveAhead")
                assert "no stop: no Bowl in view within 1 m" in reply.reasoning
        assert planner.decide(_bowl_ahead(then_pickup, 0, 2.0)).decision.kind == "stop"
