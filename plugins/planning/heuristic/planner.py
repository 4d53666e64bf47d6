"""The `heuristic` planner itself: memory across decisions, and which piece decides."""

from __future__ import annotations

import time

from step_framework.errors import UserError
from step_framework.stages import BuildContext, StageBase
from step_framework.types import Decision, Episode, PlannerInput, PlannerReply, Subgoal
from step_framework.vocabulary import Vocabulary

from ..params import HeuristicParams
from ..scene import marker_xy
from .approach import approach
from .context import Context
from .explore import explore
from .interact import interact
from .memory import EpisodeMemory, SubgoalMemory
from .moves import look, rotate_left
from .outcome import learn_from_last
from .search import close_after_search
from .targets import on_map, places_to_skip, target_of, where_words
from .view import objects_in_view, sight_target, surface_in_view


class HeuristicPlanner(StageBase):
    """Rule-based point-level planner with an explicit, input-derived chain of thought."""

    def __init__(self, params: HeuristicParams, vocabulary: Vocabulary) -> None:
        self.params = params
        self.vocabulary = vocabulary
        self.episode = EpisodeMemory()
        self.subgoal = SubgoalMemory()

    def reset(self, episode: Episode) -> None:
        self.episode = EpisodeMemory()
        self.subgoal = SubgoalMemory()

    def decide(self, planner_input: PlannerInput) -> PlannerReply:
        started = time.perf_counter()
        thoughts: list[str] = []
        decision = self._decide(planner_input, thoughts)
        reasoning = " ".join(thoughts)
        m = self.episode
        m.last_step = planner_input.step
        m.last_marker = None
        if decision.kind == "marker" and decision.marker_id in planner_input.markers:
            m.last_marker = marker_xy(planner_input.markers[decision.marker_id])
            m.walked.append(m.last_marker)
        return PlannerReply(
            decision,
            reasoning=reasoning,
            raw_text=f"Reasoning: {reasoning}\nDecision: {decision.describe()}",
            latency_ms=(time.perf_counter() - started) * 1000.0,
        )

    def _context(self, inp: PlannerInput, thoughts: list[str]) -> Context:
        """This decision's context; a new subgoal memory when the subgoal changed."""
        if inp.subgoal is not None:
            key = (inp.subgoal_index, inp.subgoal)
            if key != self.subgoal.key:
                self.subgoal = SubgoalMemory(key=key)  # the map has grown since: every place gets another chance
        return Context(inp, thoughts, self.params, self.vocabulary, self.episode, self.subgoal)

    def _decide(self, inp: PlannerInput, thoughts: list[str]) -> Decision:
        if self.episode.initial_pitch is None:
            self.episode.initial_pitch = inp.observation.camera_pitch_deg
        ctx = self._context(inp, thoughts)
        if inp.segmentation is not None:
            seen = objects_in_view(ctx)
            ctx.think(f"I see {', '.join(seen)}." if seen else "I see no objects, only floor and walls.")
        if inp.feedback:
            ctx.think(f"Last decision feedback: {inp.feedback}.")
        if inp.subgoal is None:
            return _without_subgoal(ctx)
        ctx.subgoal.decisions += 1
        subgoal, target, early = _what_to_act_on(ctx, inp.subgoal)
        if early is not None:
            return early
        ctx.think(f"Subgoal {inp.subgoal_index + 1}/{len(inp.subgoals)}: {subgoal.action} {target}.")
        if target is None:
            ctx.think("The subgoal names no target, so I consider it done.")
            return Decision("stop")
        learn_from_last(ctx)
        if ctx.subgoal.already:
            ctx.think(f"The environment says the {target} already is as the subgoal wants; moving on.")
            return Decision("stop")
        return _pursue(ctx, subgoal, target)


def _what_to_act_on(ctx: Context, subgoal: Subgoal) -> tuple[Subgoal, str | None, Decision | None]:
    """The subgoal to pursue now and its target: a put with nothing in hand picks the object up
    first; a put with no receptacle uses a surface in reach (or looks for one: the decision)."""
    inp, s = ctx.inp, ctx.subgoal
    target = target_of(subgoal)
    if subgoal.action == "put" and subgoal.target and inp.observation.held_object is None:
        # Nothing in hand (the pickup was skipped or failed): fetch the object first.
        ctx.think(f"I am not holding the {subgoal.target}; I must pick it up before I can put it.")
        return Subgoal("pickup", subgoal.target, None, subgoal.text), subgoal.target, None
    if subgoal.action == "put" and target is None and inp.segmentation is not None:
        target = surface_in_view(ctx, subgoal.target)
        if target is not None:
            ctx.think(f"The subgoal says put the {subgoal.target} down; the {target} in front of me will do.")
            return subgoal, target, None
        tilt = look(ctx, down=True) if s.looked < ctx.params.max_surface_looks else None
        s.looked += int(tilt is not None)
        ctx.think(f"I must put the {subgoal.target} down but see no surface in reach; I "
                  + ("look down." if tilt else "turn."))
        return subgoal, None, tilt or rotate_left()
    return subgoal, target, None


def _pursue(ctx: Context, subgoal: Subgoal, target: str) -> Decision:
    """Where the target is decides: interact when in reach, stop a navigate that has arrived,
    else approach it (after closing a container opened while searching)."""
    inp, p, s = ctx.inp, ctx.params, ctx.subgoal
    avoid = places_to_skip(ctx, subgoal, target)
    seen = sight_target(ctx, target, avoid)
    in_reach = seen is not None and seen.range_m <= p.reach_m
    if s.decisions > p.max_subgoal_decisions and not in_reach:
        ctx.think(f"I spent {s.decisions - 1} decisions on it without success; moving on.")
        return Decision("stop")
    mapped = on_map(inp, target, avoid)
    ctx.think(where_words(target, seen, mapped))
    if avoid:
        ctx.think(f"I skip the {target} at {len(avoid)} place(s) I already dealt with.")
    tidy = close_after_search(ctx, subgoal, target, seen)
    if tidy is not None:
        return tidy
    if subgoal.action == "navigate":
        if seen is not None and seen.distance_m <= p.navigate_done_m:
            ctx.think(f"It is within {p.navigate_done_m:.1f} m and in view, so I am there.")
            return Decision("stop")
    elif seen is not None and seen.range_m <= p.reach_m:
        return interact(ctx, subgoal, target, seen)
    return approach(ctx, target, seen, mapped)


def _without_subgoal(ctx: Context) -> Decision:
    """No decomposer: explore for a few decisions, then stop."""
    ctx.episode.decisions_without_subgoal += 1
    if ctx.episode.decisions_without_subgoal > ctx.params.max_decisions_without_subgoal:
        ctx.think("I have no subgoal to pursue and have looked around; I stop.")
        return Decision("stop")
    ctx.think("There is no subgoal (no decomposer), so I explore.")
    return explore(ctx)


def build(params: HeuristicParams, context: BuildContext) -> HeuristicPlanner:
    """Factory registered as planner ``heuristic``."""
    vocabulary = context.vocabulary()
    if vocabulary is None:
        raise UserError("planner 'heuristic' needs an environment to read its vocabulary from",
                        hint="name an environment in the recipe")
    return HeuristicPlanner(params, vocabulary)
