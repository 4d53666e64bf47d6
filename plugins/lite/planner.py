"""The ``step_lite`` planner stage: STEP-lite's network deciding from the prompt a VLM would get."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from step_framework.errors import UserError
from step_framework.outcomes import DecisionOutcomes
from step_framework.stages import BuildContext, StageBase
from step_framework.types import (
    SUBGOAL_INTERACTIONS,
    BaseAction,
    Decision,
    Episode,
    FailureCode,
    PlannerInput,
    PlannerReply,
    Subgoal,
    record_to_dict,
)
from step_plugins.data.keyframe import SECTORS, sector
from step_plugins.data.sight import Sight, sight_at
from step_plugins.data.visits import floor_xy, visits_at
from step_plugins.vlm.params import PromptParams
from step_plugins.vlm.pointing import prompt_points
from step_plugins.vlm.prompts import build_prompt

from .features import (
    CHOICES,
    CONTAINER_ACTIONS,
    CONTAINER_CHOICES,
    INTERACT,
    CLOSE,
    MARKER,
    NAVIGATE,
    OPEN,
    STOP,
    Categories,
    LiteInput,
    SubgoalMemory,
    encode,
)
from .ensemble import DifferentNetworks, Ensemble
from .limits import PitchLimits, blocked_ahead
from .mapped import MappedChannels
from .model import StepLite
from .params import StepLiteParams
from .openings import Openings
from .placed import Placed, fetched_category
from .revisits import Revisits
from .weights import load
from .where import GRID


def encode_input(planner_input: PlannerInput, categories: Categories, prompt_params: PromptParams,
                 outcomes: Sequence[FailureCode | None] | None = None,
                 visited: Sequence[tuple[float, float]] | None = None,
                 subgoal_decisions: int | None = None, search_decisions: int | None = None,
                 memory: SubgoalMemory | None = None, sight: Sight | None = None,
                 measure_sight: bool = True) -> LiteInput:
    """The network's input for one decision, computed live from the prompt a VLM planner would
    get: exactly what the data engine's sample of the same moment encodes to. ``outcomes``: how
    each decision of ``planner_input.history`` went
    (:class:`~step_framework.outcomes.DecisionOutcomes`); ``visited``: where the earlier
    decisions were taken (:mod:`step_plugins.data.visits`); ``subgoal_decisions``: how many
    decisions were taken for the current subgoal before this one, ``search_decisions`` how many of
    them while its object was not known (None: it is known now); ``memory`` what was walked to
    and opened for the subgoal; ``sight`` what the view showed by depth (a keyframe's, whose
    input no longer has depth and masks; None: measured here from ``planner_input`` with
    :func:`~step_plugins.data.sight.sight_at`, as the data engine measures it for a sample, unless
    ``measure_sight`` is off: a network that does not read it gets zeros)."""
    prompt = build_prompt(planner_input, prompt_params)
    points = prompt_points(planner_input, prompt.view_image, prompt.map_image)
    visits = None if visited is None else visits_at(planner_input, visited)
    return encode(prompt.view_image, prompt.map_image, points, categories, planner_input.subgoal,
                  planner_input.observation.held_object, planner_input.history, planner_input.failure, outcomes,
                  planner_input.subgoals_left, visits, subgoal_decisions, search_decisions, memory,
                  sight if sight is not None or not measure_sight else sight_at(planner_input))


@dataclass
class _SubgoalRecord:
    """What the planner keeps about the subgoal it is working on (a new subgoal starts afresh)."""

    key: tuple[int, Subgoal | None]  # (subgoal index, subgoal)
    calls: int = 0  # calls for it before this one
    unknown_calls: int = 0  # of them, made while its object was not known
    memory: SubgoalMemory = SubgoalMemory()  # the categories walked to and opened for it


def where_sector(logits: torch.Tensor) -> str:
    """The sector (heading up: up is ahead) of the likeliest where-to-look cell."""
    cy, cx = divmod(int(logits.argmax()), GRID)
    dx, dy = cx + 0.5 - GRID / 2, cy + 0.5 - GRID / 2
    return sector(math.degrees(math.atan2(dx, -dy)))


def batch_of(encoded: LiteInput, device: torch.device | str = "cpu") -> dict[str, torch.Tensor]:
    """A batch of one encoded input."""
    return {name: torch.from_numpy(np.ascontiguousarray(value)[None]).to(device) for name, value in vars(encoded).items()}


class StepLitePlanner(StageBase):
    """Decides with a :class:`~step_plugins.lite.model.StepLite` network (argmax, deterministic).

    A network with the ``containers`` part may open or close a container: one of the ``openable``
    categories (the environment's vocabulary) that the planner input's segmentation shows on at
    least ``min_container_pixels`` pixels within ``container_reach_m`` (by the observation's
    depth); without one the two choices are ruled out. The decision names the category only; the
    loop finds its pixels in the same segmentation. A network with the ``navigate`` part may walk
    to a category the planner input's semantic map shows (``Decision(kind="navigate")``, the
    local planner's walk to its nearest instance), not to the one the previous decision walked to
    and, with ``walk_once``, to none it walked to before for the same subgoal."""

    def __init__(self, model: StepLite | Ensemble, params: StepLiteParams, openable: frozenset[str] | None = None) -> None:
        self.model = model.to(params.device)
        for network in (model.members if isinstance(model, Ensemble) else [model]):
            network.reuse_unchanged()  # the map often stays the same from one decision to the next
        self.params = params
        self.openable = openable  # the environment's categories that open and close (None: any)
        self.categories = Categories(model.config.categories)
        self._rng = torch.Generator().manual_seed(params.seed)
        self._failed: set[Decision] = set()
        self._outcomes = DecisionOutcomes()
        self._visited: list[tuple[float, float]] = []  # where each earlier call of the episode was
        self._subgoal: _SubgoalRecord | None = None
        self._revisits = Revisits()
        self._openings = Openings()
        self._placed = Placed()
        self._pitch_limits = PitchLimits()
        self._mapped = MappedChannels()
        if params.threads and params.device == "cpu":
            torch.set_num_threads(params.threads)

    def reset(self, episode: Episode) -> None:
        self._rng = torch.Generator().manual_seed(self.params.seed + episode.seed)
        self._mapped = MappedChannels()
        self._failed.clear()
        self._outcomes.clear()
        self._visited.clear()
        self._subgoal = None
        self._revisits.clear()
        self._openings.clear()
        self._placed.clear()
        self._pitch_limits.clear()

    def encode(self, planner_input: PlannerInput, outcomes: Sequence[FailureCode | None] | None = None,
               visited: Sequence[tuple[float, float]] | None = None, subgoal_decisions: int | None = None,
               search_decisions: int | None = None, memory: SubgoalMemory | None = None) -> LiteInput:
        return encode_input(planner_input, self.categories, self.params.prompt, outcomes, visited, subgoal_decisions,
                            search_decisions, memory, measure_sight=self.model.config.sight)

    @torch.inference_mode()  # as no_grad, with no version counters: the same numbers, about 10 % faster
    def decide(self, planner_input: PlannerInput) -> PlannerReply:
        started = time.perf_counter()
        if planner_input.subgoal is None and self.params.stop_without_subgoal:
            return PlannerReply(decision=Decision(kind="stop"), reasoning="no subgoal to pursue; stop",
                                latency_ms=round((time.perf_counter() - started) * 1000.0, 3))
        # visit counts, subgoal and search ages only for a network that reads them: the others
        # would throw them away
        config, record = self.model.config, self._subgoal_record(planner_input)
        unknown = config.search_age and not self._target_known(planner_input)
        encoded = self.encode(planner_input, self._outcomes.update(planner_input),
                              self._visited if config.visits else None, record.calls if config.subgoal_age else None,
                              record.unknown_calls if unknown else None, record.memory if config.memory else None)
        record.calls += 1
        record.unknown_calls += int(unknown)
        self._visited.append(floor_xy(planner_input.observation.pose))
        out = self.model(batch_of(encoded, self.params.device))
        kind, scores = out["kind"][0].clone(), out["markers"][0].clone()
        interaction = SUBGOAL_INTERACTIONS.get(planner_input.subgoal.action) if planner_input.subgoal else None
        in_reach = self._pixels_in_reach(planner_input) if "container" in out or self.params.interact_in_reach else None
        if interaction is None or (self.params.interact_in_reach and not self._aimed_at_in_reach(planner_input, in_reach)):
            kind[INTERACT] = float("-inf")
        aim, masked = self._fetch_another(planner_input, kind) if self.params.fetch_another else (None, "")
        masked += self._mask_moves_that_fail(planner_input, kind)
        masked += self._hold_final_stop(planner_input, kind)
        named = self._containers_in_view(in_reach, out["container"][0]) if "container" in out else {}
        if self.params.remember_openings and named:
            self._openings.update(planner_input)
            self._rule_out_known_states(planner_input, named)
        if "destination" in out:
            named[NAVIGATE] = self._destinations_on_map(planner_input, out["destination"][0])
        masked += self._mask_failed(planner_input, encoded, kind, scores, named) if self.params.avoid_failed else ""
        if self.params.avoid_repeats:
            masked += self._mask_repeats(planner_input, encoded, kind, scores, named)
        for named_choice, categories in named.items():
            if torch.isinf(categories).all():
                kind[named_choice] = float("-inf")
            elif self.params.marginal_choices:
                head = out["destination" if named_choice == NAVIGATE else "container"][0]
                kind[named_choice] += torch.logsumexp(torch.log_softmax(head, 0)[~torch.isinf(categories)], 0)
        choice = self._pick(kind)
        row = self._pick(scores) if choice == MARKER else -1
        category = self.categories.names[self._pick(named[choice])] if choice in named else None
        decision = self._decision(choice, row, encoded, planner_input, interaction, category)
        if aim is not None and choice == INTERACT:
            decision = dataclasses.replace(decision, target_pixel=aim)
        if self.params.fetch_another:
            self._placed.acting(planner_input, decision.action if decision.kind == "interaction" else None)
        record.memory = record.memory.after(record_to_dict(decision))
        if self.params.avoid_repeats:
            self._revisits.record(planner_input, decision)
        if self.params.remember_openings and decision.kind == "interaction":
            self._openings.acting(planner_input, decision.action, decision.target)
        known = torch.sigmoid(out["known"][0])
        p = torch.softmax(kind, dim=0)[choice]
        look = f", look {where_sector(out['where'][0, 0])}" if "where" in out else ""
        what = CHOICES[choice] if category is None else f"{CHOICES[choice]} {category}"
        reasoning = (f"target known {known[0]:.2f}, in view {known[1]:.2f}, sector "
                     f"{SECTORS[int(out['sector'][0].argmax())]}{look}; {what} p={p:.2f}{masked}")
        return PlannerReply(decision=decision, reasoning=reasoning,
                            latency_ms=round((time.perf_counter() - started) * 1000.0, 3))

    def _fetch_another(self, planner_input: PlannerInput, kind: torch.Tensor) -> tuple[tuple[int, int] | None, str]:
        """While the subgoal fetches another object of a category the agent put down
        (:mod:`~step_plugins.lite.placed`): rule out the stop of its ``navigate`` and the
        interaction of its ``pickup`` unless another instance shows in the view; returns the
        pixel of that instance (the pickup's aim) and a note for the reasoning."""
        self._placed.update(planner_input)
        category = fetched_category(planner_input)
        if category is None or not self._placed.places(category):
            return None, ""
        other = self._placed.other(planner_input, category)
        if other is not None:
            return other.pixel, ""
        assert planner_input.subgoal is not None
        kind[STOP if planner_input.subgoal.action == "navigate" else INTERACT] = float("-inf")
        return None, f" (not the {category} it put down)"

    def _hold_final_stop(self, planner_input: PlannerInput, kind: torch.Tensor) -> str:
        """With ``final_stop_m``: rule out the stop that ends an episode on a navigate (ObjectNav's
        success needs the target near and in view) unless the view shows the target that near,
        measured as the heuristic measures its own stop; never the last choice left."""
        limit, subgoal = self.params.final_stop_m, planner_input.subgoal
        if limit is None or subgoal is None or subgoal.action != "navigate" or planner_input.subgoals_left != 0:
            return ""
        if torch.isinf(torch.cat([kind[:STOP], kind[STOP + 1:]])).all():
            return ""
        seen = sight_at(planner_input)
        near = seen.objects.get(subgoal.target) if seen is not None else None
        if seen is None or (near is not None and near.distance_m is not None and near.distance_m <= limit):
            return ""
        kind[STOP] = float("-inf")
        return f" (no stop: no {subgoal.target} in view within {limit:g} m)"

    def _mask_moves_that_fail(self, planner_input: PlannerInput, kind: torch.Tensor) -> str:
        """Rule out the base actions the planner can tell will fail (:mod:`~step_plugins.lite.limits`):
        a look that failed at this camera pitch before, a step into something in view."""
        ruled_out = []
        if self.params.remember_pitch_limits:
            self._pitch_limits.update(planner_input)
            ruled_out += self._pitch_limits.ruled_out(planner_input)
        if self.params.move_clear_m is not None and blocked_ahead(planner_input, self.params.move_clear_m):
            ruled_out.append(BaseAction.MOVE_AHEAD.value)
        for action in ruled_out:
            kind[CHOICES.index(action)] = float("-inf")
        return f" (not {', '.join(ruled_out)}: it would fail)" if ruled_out else ""

    def _pick(self, logits: torch.Tensor) -> int:
        """Argmax, or a draw at ``temperature`` from the episode's own generator."""
        if self.params.temperature == 0:
            return int(logits.argmax())
        probs = torch.softmax(logits / self.params.temperature, dim=0)
        return int(torch.multinomial(probs, 1, generator=self._rng))

    def _pixels_in_reach(self, planner_input: PlannerInput) -> dict[str, int] | None:
        """How many pixels of each category the planner input's segmentation shows within
        ``container_reach_m`` (by the observation's depth); None without a segmentation."""
        segmentation = planner_input.segmentation
        if segmentation is None:
            return None
        ids = segmentation.class_ids
        depth, reach = planner_input.observation.depth, self.params.container_reach_m
        counted = ids >= 0
        if reach is not None and depth.shape == ids.shape:  # within reach: what an interaction can touch
            counted &= depth <= reach
        counts = np.bincount(ids[counted].ravel(), minlength=len(segmentation.categories))
        return dict(zip(segmentation.categories, counts.tolist()))

    def _containers_in_view(self, in_reach: dict[str, int] | None, logits: torch.Tensor) -> dict[int, torch.Tensor]:
        """The container head's ``logits`` for each container choice, -inf at every category that
        is not an openable one in view and reach (``in_reach``: :meth:`_pixels_in_reach`; every one
        without a segmentation, and always at the unknown category)."""
        shown = np.zeros(len(self.categories), dtype=bool)  # filled in numpy: a tensor's item writes are slow
        for name, pixels in (in_reach or {}).items():
            index = self.categories.index(name)
            opens = self.openable is None or name in self.openable
            shown[index] = bool(index) and opens and pixels >= self.params.min_container_pixels
        in_view = logits.masked_fill(~torch.from_numpy(shown).to(logits.device), float("-inf"))
        return {choice: in_view.clone() for choice in CONTAINER_ACTIONS}

    def _rule_out_known_states(self, planner_input: PlannerInput, named: dict[int, torch.Tensor]) -> None:
        """No opening of a container near here that the agent left open, no closing of one it
        left closed (:mod:`~step_plugins.lite.openings`)."""
        for name, opened in self._openings.states_near(planner_input).items():
            index = self.categories.index(name)
            if index:
                named[OPEN if opened else CLOSE][index] = float("-inf")

    def _aimed_at_in_reach(self, planner_input: PlannerInput, in_reach: dict[str, int] | None) -> bool:
        """Whether the subgoal's object shows on ``min_container_pixels`` pixels in reach (True
        without a segmentation: it cannot tell)."""
        if in_reach is None or planner_input.subgoal is None:
            return True
        return in_reach.get(planner_input.subgoal.aimed_at or "", 0) >= self.params.min_container_pixels

    def _destinations_on_map(self, planner_input: PlannerInput, logits: torch.Tensor) -> torch.Tensor:
        """The destination head's ``logits``, -inf at every category the semantic map does not
        show, at the unknown category and at the one the previous decision walked to."""
        ruled_out = set(self._subgoal_record(planner_input).memory.walked) if self.params.walk_once else set()
        history = planner_input.history
        if history and history[-1].kind == "navigate" and history[-1].target:
            ruled_out.add(history[-1].target)
        shown = np.zeros(len(self.categories), dtype=bool)
        semantic_map = planner_input.semantic_map
        if semantic_map is not None:
            for channel, name in enumerate(semantic_map.categories):
                index = self.categories.index(name)
                if index and name not in ruled_out:  # only the channels that can matter are read
                    shown[index] = self._mapped.holds(semantic_map, channel)
        return logits.masked_fill(~torch.from_numpy(shown).to(logits.device), float("-inf"))

    def _target_known(self, planner_input: PlannerInput) -> bool:
        """Whether the subgoal's object is labelled on the rendered map or shows in the view on
        ``min_container_pixels`` pixels: the data engine's ``meta.facts.known``, from the inputs."""
        target = planner_input.subgoal.aimed_at if planner_input.subgoal is not None else None
        if not target:
            return False
        rendered = planner_input.rendered_map
        if rendered is not None and any(label.category == target for label in rendered.labels):
            return True
        segmentation = planner_input.segmentation
        if segmentation is None or target not in segmentation.categories:
            return False
        index = list(segmentation.categories).index(target)
        return int(np.count_nonzero(segmentation.class_ids == index)) >= self.params.min_container_pixels

    def _subgoal_record(self, planner_input: PlannerInput) -> _SubgoalRecord:
        """The record of the planner input's subgoal (a new one when the subgoal changed)."""
        key = (planner_input.subgoal_index, planner_input.subgoal)
        if self._subgoal is None or self._subgoal.key != key:
            self._subgoal = _SubgoalRecord(key)
        return self._subgoal

    def _mask_failed(self, planner_input: PlannerInput, encoded: LiteInput, kind: torch.Tensor, scores: torch.Tensor,
                     named: dict[int, torch.Tensor] | None = None) -> str:
        """Rule out every decision that failed since the last one that worked (the network cannot
        see why a decision failed, so it would repeat it, or swap between two that fail); all of
        them again when nothing would be left. See :meth:`_rule_out`."""
        if planner_input.failure is None or not planner_input.history:
            self._failed.clear()
            return ""
        self._failed.add(planner_input.history[-1])
        if not self._rule_out(self._failed, planner_input, encoded, kind, scores, named or {}):
            self._failed.clear()  # everything failed here: let the network choose again
            return ""
        return " (not " + ", ".join(sorted(d.describe() for d in self._failed)) + ": failed here)"

    def _mask_repeats(self, planner_input: PlannerInput, encoded: LiteInput, kind: torch.Tensor,
                      scores: torch.Tensor, named: dict[int, torch.Tensor]) -> str:
        """Rule out the decisions taken before from this state in this subgoal
        (:mod:`~step_plugins.lite.revisits`); all of them again when nothing would be left."""
        taken = self._revisits.taken_here(planner_input)
        if not taken:
            return ""
        if not self._rule_out(taken, planner_input, encoded, kind, scores, named):
            taken.clear()  # every choice was taken here before: the next round starts afresh
            return ""
        return " (not " + ", ".join(sorted(d.describe() for d in taken)) + ": taken here before)"

    def _rule_out(self, decisions: set[Decision], planner_input: PlannerInput, encoded: LiteInput,
                  kind: torch.Tensor, scores: torch.Tensor, named: dict[int, torch.Tensor]) -> bool:
        """Mask ``decisions`` in place: those markers, base actions, walks or interactions; False
        (and nothing masked) when no choice would be left. ``named``: the category logits of each
        choice that names one (:meth:`_containers_in_view`, :meth:`_destinations_on_map`): a walk
        rules out its category, and an opening or closing that is not the subgoal's own
        interaction rules out that category for that choice, and the choice when none is left."""
        kind_masked, scores_masked = kind.clone(), scores.clone()
        named_masked = {choice: logits.clone() for choice, logits in named.items()}
        for decision in decisions:
            if decision.kind == "marker":
                scores_masked[torch.from_numpy(np.flatnonzero(encoded.marker_ids == decision.marker_id))] = float("-inf")
            elif decision.kind == "interaction":
                named_choice = CONTAINER_CHOICES.get(str(decision.action))
                if named_choice in named_masked:
                    named_masked[named_choice][self.categories.index(decision.target)] = float("-inf")
                if named_choice not in named_masked or _is_own_interaction(decision, planner_input):
                    kind_masked[INTERACT] = float("-inf")
            elif decision.kind == "navigate" and NAVIGATE in named_masked and decision.target:
                named_masked[NAVIGATE][self.categories.index(decision.target)] = float("-inf")
            elif decision.kind == "base_action" and decision.action in CHOICES:
                kind_masked[CHOICES.index(str(decision.action))] = float("-inf")
            elif decision.kind == "stop":  # a repeat only: a stop never fails
                kind_masked[STOP] = float("-inf")
        if torch.isinf(scores_masked).all():
            kind_masked[MARKER] = float("-inf")
        for named_choice, logits in named_masked.items():
            if torch.isinf(logits).all():
                kind_masked[named_choice] = float("-inf")
        if torch.isinf(kind_masked).all():
            return False
        kind.copy_(kind_masked)
        scores.copy_(scores_masked)
        for named_choice, logits in named_masked.items():
            named[named_choice].copy_(logits)
        return True

    @staticmethod
    def _decision(choice: int, row: int, encoded: LiteInput, planner_input: PlannerInput,
                  interaction: str | None, category: str | None = None) -> Decision:
        if choice == MARKER:
            return Decision(kind="marker", marker_id=int(encoded.marker_ids[row]))
        if choice == STOP:
            return Decision(kind="stop")
        if choice == INTERACT:
            subgoal = planner_input.subgoal
            assert subgoal is not None and interaction is not None
            return Decision(kind="interaction", action=interaction, target=subgoal.aimed_at)
        if choice in CONTAINER_ACTIONS:
            assert category is not None
            return Decision(kind="interaction", action=CONTAINER_ACTIONS[choice], target=category)
        if choice == NAVIGATE:
            assert category is not None
            return Decision(kind="navigate", target=category)
        return Decision(kind="base_action", action=BaseAction(CHOICES[choice]).value)


def _is_own_interaction(decision: Decision, planner_input: PlannerInput) -> bool:
    """Whether ``decision`` is the subgoal's own interaction (its action, on the object it aims at)."""
    subgoal = planner_input.subgoal
    return (subgoal is not None and SUBGOAL_INTERACTIONS.get(subgoal.action) == decision.action
            and decision.target == subgoal.aimed_at)


def make_step_lite_planner(params: StepLiteParams, context: BuildContext) -> StepLitePlanner:
    """Factory of the ``step_lite`` planner; a container is one the environment's vocabulary
    says opens (any category without a vocabulary)."""
    vocabulary = context.vocabulary()
    return StepLitePlanner(load_networks(params), params, vocabulary.openable if vocabulary is not None else None)


def load_networks(params: StepLiteParams) -> StepLite | Ensemble:
    """The network of ``params.weights``, or with ``params.ensemble`` all of them as one; a member
    that is another network is a UserError naming its field."""
    first = load(params.weights, params.sha256)
    if not params.ensemble:
        return first
    members = [first] + [load(m.weights, m.sha256, where=f"planner.params.ensemble[{i}].weights")
                         for i, m in enumerate(params.ensemble)]
    try:
        return Ensemble(members)
    except DifferentNetworks as exc:
        i = exc.index - 1
        raise UserError(f"planner.params.ensemble[{i}].weights: {params.ensemble[i].weights} is another network than "
                        f"planner.params.weights (it differs in {', '.join(exc.fields)})",
                        hint="an ensemble's members read the same inputs: train them with the same model section "
                             "and dataset vocabulary") from None
