"""Who drives an on-policy episode (DAgger): the learner or the teacher, and what each state was.

:class:`OnPolicyDriver` takes the planner's seat in the episode loop. At every decision it
makes the keyframe of the state the loop is in, has the :class:`~.labeller.Labeller` label it,
and lets the teacher act with probability β (DAgger's β_n), drawn once per episode or at each
decision (:class:`Mixing`), else the learner (the recipe's planner, as the loop built it). The
teacher acts by executing its own label, so with β = 1 the episode is the teacher's; a state it
has no label for is the learner's. :class:`VisitObserver` keeps the environment's last
observation (ids included) that the keyframes' ground truth comes from.

The draws come from a generator seeded by the recipe's seed, the round and the episode id, so
the same recipe gives the same trajectory whatever the number of workers.
"""

from __future__ import annotations

import random
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

from step_framework.observer import EpisodeObserver
from step_framework.outcomes import DecisionOutcomes
from step_framework.stages import StageBase
from step_framework.types import Action, Episode, EpisodeSpec, Observation, PlannerInput, PlannerReply, record_to_dict

from .keyframe import Keyframe
from .labeller import Label, Labeller
from .visits import floor_xy


class Mixing:
    """Whether the teacher acts: probability ``beta``, drawn ``per`` episode or decision."""

    def __init__(self, beta: float, per: Literal["episode", "step"], seed: str) -> None:
        self.beta = beta
        self.per = per
        self.seed = seed
        self._rng = random.Random(seed)
        self._episode = False

    def start(self, episode_id: str) -> None:
        self._rng = random.Random(f"{self.seed}:{episode_id}")
        self._episode = self._rng.random() < self.beta

    def teacher_acts(self) -> bool:
        return self._episode if self.per == "episode" else self._rng.random() < self.beta


@dataclass
class Visit:
    """One decision of an on-policy episode: the state's keyframe, its label, who acted and how."""

    keyframe: Keyframe
    label: Label
    driver: str  # "learner" or "teacher"
    acted: PlannerReply


class VisitObserver(EpisodeObserver):
    """Keeps the episode and the environment's latest observation (the keyframes' ground truth)."""

    def __init__(self) -> None:
        self.episode: EpisodeSpec | None = None
        self.observation: Observation | None = None

    def episode_start(self, episode: EpisodeSpec, observation: Observation) -> None:
        self.episode, self.observation = episode, observation

    def after_action(self, episode: EpisodeSpec, action: Action, observation: Observation) -> None:
        self.observation = observation


class OnPolicyDriver(StageBase):
    """The planner seat of one worker's on-policy episodes (see the module docstring).

    ``make_keyframe(planner_input, episode, observation)`` builds a state's keyframe."""

    def __init__(self, learner: Any, labeller: Labeller, mixing: Mixing,
                 make_keyframe: Callable[[PlannerInput, EpisodeSpec, Observation], Keyframe]) -> None:
        self.learner = learner
        self.labeller = labeller
        self.mixing = mixing
        self.make_keyframe = make_keyframe
        self.observer = VisitObserver()
        self.outcomes = DecisionOutcomes()
        self.visits: list[Visit] = []
        self.positions: list[tuple[float, float]] = []  # where each earlier decision was taken

    def reset(self, episode: Episode) -> None:
        """``episode`` is the planner's (public) view: the learner and the search teacher get it."""
        if hasattr(self.learner, "reset"):
            self.learner.reset(episode)
        self.labeller.reset(episode)
        self.mixing.start(episode.episode_id)
        self.outcomes.clear()
        self.visits = []
        self.positions = []

    def decide(self, planner_input: PlannerInput) -> PlannerReply:
        episode, observation = self.observer.episode, self.observer.observation
        assert episode is not None and observation is not None, "the loop tells its observer first"
        keyframe = self.make_keyframe(planner_input, episode, observation)
        keyframe.history_outcomes = tuple(None if code is None else code.value
                                          for code in self.outcomes.update(planner_input))
        keyframe.visited = tuple(self.positions)
        self.positions.append(floor_xy(planner_input.observation.pose))
        label = self.labeller.label(keyframe, planner_input)
        teacher = self.mixing.teacher_acts()  # drawn at every decision, label or not: the draws stay in step
        if teacher and label.act is not None:
            reply = PlannerReply(label.act, reasoning=f"teacher: {label.source} ({label.reason})")
        else:
            reply = self.learner.decide(planner_input)
        self.visits.append(Visit(keyframe, label, "teacher" if teacher and label.act is not None else "learner", reply))
        return reply

    def close(self) -> None:
        if hasattr(self.learner, "close"):
            self.learner.close()


def labelled_keyframes(visits: list[Visit], round_index: int) -> tuple[list[Keyframe], dict[str, Any]]:
    """The keyframes of an episode's visits that have a label, each with its on-policy ``meta``,
    and the episode's counts. Decisions at the same step and subgoal (a marker the local planner
    could not walk to) are one state: the last one is kept, with the outcome it was told."""
    counts: Counter[str] = Counter()
    by_key: dict[str, Keyframe] = {}
    previous: str | None = None  # who acted at the decision before: who led to this state
    for visit in visits:
        k, label = visit.keyframe, visit.label
        reached_by, previous = previous, visit.driver
        counts["decisions"] += 1
        counts[f"driver/{visit.driver}"] += 1
        failure = k.planner_input.failure
        counts["failure_keyframes"] += int(failure is not None)
        if label.decision is None:
            counts[f"no_label/{label.source}/{label.reason}"] += 1
            continue
        counts[f"label/{label.source}"] += 1
        k.label, k.lookahead = label.decision, label.lookahead
        k.meta = {
            "round": round_index,
            "split_episode_id": k.episode.episode_id,
            "driver": visit.driver,
            "reached_by": reached_by,
            "acted": record_to_dict(visit.acted.decision),
            "failure": None if failure is None else failure.value,
            "label_source": label.source,
            "label_reason": label.reason,
            "expert_action": label.expert_action,
        }
        if k.key() in by_key:
            counts["same_state_repeats"] += 1
        by_key[k.key()] = k
    kept = sorted(by_key.values(), key=lambda k: (k.step, k.subgoal_index))
    counts["labelled_failure_keyframes"] = sum(1 for k in kept if k.meta["failure"] is not None)
    counts["reached_by_learner"] = sum(1 for k in kept if k.meta["reached_by"] == "learner")
    return kept, dict(sorted(counts.items()))
