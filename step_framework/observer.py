"""An observer of one :class:`~step_framework.loop.EpisodeRunner`: the life-cycle moments, for one caller.

The life-cycle hooks (:mod:`.hookspecs`) reach every registered plugin in every episode of a
run. A job that drives the episode loop for its own ends (the data engine keeps a keyframe per
decision) passes an :class:`EpisodeObserver` to its runner instead: it is called at the same
moments as the hooks, right after them, and only for that runner's episodes. The base class does
nothing; override the methods you need. An exception an observer raises ends the episode as an
error, like one a stage raises.
"""

from __future__ import annotations

from .types import Action, EpisodeSpec, Observation, PlannerInput, PlannerReply


class EpisodeObserver:
    """Sees one runner's episodes: the first observation, each planner call, each low-level action."""

    def episode_start(self, episode: EpisodeSpec, observation: Observation) -> None:
        """After the environment and the stages are reset (as ``step_episode_start``)."""

    def after_decision(self, episode: EpisodeSpec, planner_input: PlannerInput, reply: PlannerReply) -> None:
        """After each planner call, before its decision is executed (as ``step_after_decision``)."""

    def after_action(self, episode: EpisodeSpec, action: Action, observation: Observation) -> None:
        """After each low-level action, before the limits are checked (as ``step_after_action``)."""
