"""The ``sapien`` environment stage: the household benchmark behind the core Environment protocol."""

from __future__ import annotations

from collections.abc import Collection, Iterator, Sequence
from typing import Any

import numpy as np

from step_framework.stages import BuildContext
from step_framework.vocabulary import Vocabulary
from step_framework.types import Action, EpisodeSpec, GoalStatus, Observation, Pose2D, SceneObject, Subgoal

from . import layout as layout_mod
from .advice import Advice, Advisor
from .alignment import UNALIGNED, Step, aligned_instances, aligned_prefix
from .camera import camera_to_world, intrinsics
from .expert import CameraSpec, Expert
from .params import SapienEnvParams
from .scene import cap_render_threads
from .sim import Simulator
from .splits import SplitConfig, load_or_build
from .takeover import Progress
from .tasks import goal_conditions
from .topdown import occupancy, render
from .vocabulary import VOCABULARY
from .world import ActionResult, AgentState

#: The keys of ``Observation.info`` every stage may read (all of them today: the episode's id).
PUBLIC_INFO_KEYS: frozenset[str] = frozenset({"episode_id"})


class SapienEnvironment:
    """Procedural SAPIEN apartments with ALFRED-style tasks and ObjectNav.

    Besides the Environment protocol it declares what every stage may know
    (:meth:`public_info_keys`, :meth:`public_settings`) and offers privileged helpers:
    :meth:`expert_next_action` (the expert planner's backend), :meth:`expert_advice` (the
    expert's next step from any state, for the data engine's on-policy teacher), :meth:`target_room`,
    :meth:`ground_truth_occupancy` and :meth:`top_down_image`.
    """

    def __init__(self, params: SapienEnvParams) -> None:
        self.params = params
        self.config = params.sim_config()
        self._episodes: list[EpisodeSpec] | None = None
        self.sim: Simulator | None = None
        self.episode: EpisodeSpec | None = None
        self._expert: Expert | None = None
        self._advisor: Advisor | None = None
        self._aligned: tuple[list[Step], Advisor | None, int] | None = None  # another decomposition's advisor
        self._categories: dict[int, str] = {}
        self._last_frame: object | None = None
        self.steps = 0

    # -- protocol ---------------------------------------------------------------------

    def episodes(self) -> list[EpisodeSpec]:
        if self._episodes is None:
            config = SplitConfig.from_params(self.params)
            self._episodes = load_or_build(config, self.params.cache_dir(), self.params.verify)
        return list(self._episodes)

    def vocabulary(self) -> Vocabulary:
        return VOCABULARY

    def reset(self, episode: EpisodeSpec) -> Observation:
        info = episode.info
        missing = [k for k in ("layout_seed", "object_seed", "n_rooms", "start", "task") if k not in info]
        if missing:
            raise ValueError(
                f"episode {episode.episode_id!r} was not made by the sapien environment (its info lacks "
                f"{', '.join(missing)}); use the episodes of SapienEnvironment.episodes()"
            )
        layout = layout_mod.generate(int(info["layout_seed"]), int(info["n_rooms"]), int(info["object_seed"]))
        x, y, heading, pitch = info["start"]
        previous = self.sim
        self.sim = Simulator(layout, AgentState(float(x), float(y), float(heading), float(pitch)), self.config)
        if previous is not None:  # the old scene goes only after the new one exists (render context)
            previous.close()
        self.episode = episode
        self.steps = 0
        self._expert = None
        self._advisor = None
        self._aligned = None
        self._categories = {iid: inst.category for iid, inst in layout.instances.items()}
        return self._observation(ActionResult(True))

    def step(self, action: Action) -> Observation:
        sim = self._require()
        result = sim.step(action)
        self.steps += 1
        if self._expert is not None:
            self._expert.notify(action, result.success)
        return self._observation(result)

    def goal_status(self, stopped: bool) -> GoalStatus:
        """ObjectNav's condition needs ``stopped`` (stop within 1 m of a target visible in the
        current frame); ALFRED task types count their conditions as they stand, however the
        episode ended. An ObjectNav status names its target's room type in ``extra`` (Tab. 5)."""
        sim, episode = self._require(), self.episode
        assert episode is not None
        met, total = goal_conditions(sim.world, episode.task_type, episode.info["task"]["slots"], stopped=stopped)
        extra = {"target_room": self.target_room()} if episode.task_type == "objectnav" else {}
        return GoalStatus(met, total, met == total, extra)

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None

    # -- what every stage may know --------------------------------------------------------

    def public_info_keys(self) -> frozenset[str]:
        """The keys of ``Observation.info`` that stages which are not privileged see."""
        return PUBLIC_INFO_KEYS

    def public_settings(self) -> dict[str, Any]:
        """What any stage may know about the agent's body: the angle of one rotation."""
        return {"rotate_step_deg": self.config.rotate_step_deg}

    # -- privileged helpers -------------------------------------------------------------

    def target_room(self) -> str:
        """The room type of the instance the current episode's first subgoal acts on (ObjectNav:
        its target; ``docs/results.md``, Tab. 5)."""
        sim, episode = self._require(), self.episode
        assert episode is not None
        target = sim.layout.instances[episode.info["task"]["subgoal_ids"][0]]
        return sim.layout.rooms[target.room].kind

    def expert_next_action(self) -> Action | None:
        """The expert's next action from the current state (None when it is done).

        It may take over an episode another policy started: subgoals whose effect already holds
        are skipped and navigation is planned from wherever the agent stands."""
        if self._expert is None:
            self._expert = self._new_expert()
        return self._expert.next_action()

    def expert_advice(self, subgoal_index: int, prefer: Collection[int] = (),
                      subgoals: Sequence[Subgoal] | None = None) -> Advice:
        """What the expert would do now for subgoal ``subgoal_index`` of the episode, from the
        state whatever policy drove so far (:class:`~.advice.Advisor`): redo an earlier subgoal
        whose effect is missing, put a stray object down, then plan from where the agent stands.
        ``prefer``: instance ids the asking policy could know about (seen or mapped).
        ``subgoals``: the decomposition the asking policy works from, when it is not the
        episode's own (a task decomposer's): the index is into it, and its subgoals' instances are
        found by :func:`~.alignment.aligned_instances` when first asked; a subgoal from the first
        one without an instance on gets ``none`` advice (reason ``unaligned``). Asking changes
        nothing in the episode."""
        episode = self.episode
        assert episode is not None
        if subgoals is not None and _steps(subgoals) != _steps(episode.subgoals):
            return self._aligned_advice(subgoals, subgoal_index, prefer)
        if self._advisor is None:
            expert = self._new_expert()
            self._advisor = Advisor(expert, Progress(expert.world, expert.subgoals, expert.subgoal_ids))
        return self._advisor.advise(subgoal_index, prefer)

    def _aligned_advice(self, subgoals: Sequence[Subgoal], index: int, prefer: Collection[int]) -> Advice:
        steps = _steps(subgoals)
        if self._aligned is None or self._aligned[0] != steps:
            sim, episode = self._require(), self.episode
            assert episode is not None
            ids = aligned_instances(sim.world, _steps(episode.subgoals), episode.info["task"]["subgoal_ids"], subgoals)
            n = aligned_prefix(ids)
            advisor = None
            if n:
                expert = self._new_expert(steps[:n], [int(i) for i in ids[:n] if i is not None])
                advisor = Advisor(expert, Progress(expert.world, expert.subgoals, expert.subgoal_ids))
            self._aligned = (steps, advisor, n)
        _, advisor, n = self._aligned
        if advisor is None or (index >= n and n < len(subgoals)):
            return Advice("none", index, UNALIGNED)
        return advisor.advise(index, prefer)

    def _new_expert(self, subgoals: list[Step] | None = None,
                    ids: list[int] | None = None) -> Expert:
        """The expert for the episode's own subgoals, or for ``subgoals`` with instances ``ids``."""
        sim, episode = self._require(), self.episode
        assert episode is not None
        if subgoals is None:
            subgoals = _steps(episode.subgoals)
            ids = list(episode.info["task"]["subgoal_ids"])
        assert ids is not None
        return Expert(
            sim.world, episode.task_type, subgoals, ids,
            CameraSpec(self.config.width, self.config.height, self.config.hfov_deg, self.config.eye_height),
            self.config.rotate_step_deg,
        )

    def replay_expert(self, episode: EpisodeSpec) -> Iterator[tuple[Action, Observation]]:
        """Reset to ``episode`` and replay its stored expert actions, yielding each action with
        the observation after it (what the STEP-CoT data engine consumes)."""
        self.reset(episode)
        for record in episode.info.get("expert_actions", []):
            action = Action(record["name"], object_id=record["object_id"])
            yield action, self.step(action)

    def ground_truth_occupancy(self, resolution: float, origin: tuple[float, float], shape: tuple[int, int]) -> np.ndarray:
        """Bool (rows, cols), row = y and col = x as in SemanticMap: cells that walls or furniture
        block at agent-body height."""
        return occupancy(self._require().layout, resolution, origin, shape)

    def top_down_image(self, px_per_m: int = 40, labels: bool = True) -> np.ndarray:
        """A ground-truth RGB top-down map of the current scene with the agent drawn on it."""
        sim = self._require()
        a = sim.world.agent
        return render(sim.layout, px_per_m, agent=(a.x, a.y, a.heading), labels=labels)

    # -- internals ----------------------------------------------------------------------

    def _require(self) -> Simulator:
        if self.sim is None:
            raise RuntimeError("call reset(episode) before stepping the sapien environment")
        return self.sim

    def category_of(self, instance_id: int) -> str | None:
        """The category of an instance of the current scene, seen or not (ground truth: the expert's)."""
        return self._categories.get(instance_id)

    def scene_objects(self) -> list[SceneObject]:
        """Every instance of the current scene with its category and current box (ground truth:
        for privileged code only, such as the STEP-CoT data engine), in instance-id order."""
        world = self._require().world
        out = []
        for iid in sorted(self._categories):
            lo, hi = world.aabb(iid)
            out.append(SceneObject(iid, self._categories[iid], tuple(map(float, lo)), tuple(map(float, hi))))
        return out

    def _visible_categories(self, ids: np.ndarray) -> dict[int, str]:
        """The categories of the instances in this frame only (hidden ones stay unknown)."""
        present = np.flatnonzero(np.bincount(ids.ravel())) if ids.size else ()
        return {int(i): self._categories[int(i)] for i in present if int(i) in self._categories}

    def _observation(self, result: ActionResult) -> Observation:
        sim = self._require()
        frame = sim.frame
        rgb, depth, ids = frame.rgb, frame.depth, frame.instance_ids
        if frame is self._last_frame:  # nothing changed: never hand out the same arrays twice
            rgb, depth, ids = rgb.copy(), depth.copy(), ids.copy()
        self._last_frame = frame
        w = sim.world
        a = w.agent
        held = sim.layout.instances[w.held].category if w.held is not None else None
        return Observation(
            rgb=rgb,
            depth=depth,
            intrinsics=intrinsics(self.config.width, self.config.height, self.config.hfov_deg),
            camera_to_world=camera_to_world(a.x, a.y, self.config.eye_height, a.heading, a.pitch),
            pose=Pose2D(a.x, a.y, a.heading),
            instance_ids=ids,
            instance_categories=self._visible_categories(ids),
            held_object=held,
            held_object_id=w.held,
            last_action_success=result.success,
            last_action_failure=result.failure,
            last_action_message=result.message,
            camera_pitch_deg=a.pitch,
            step=self.steps,
            info={"episode_id": self.episode.episode_id if self.episode else ""},
        )


def _steps(subgoals: Sequence[Subgoal]) -> list[Step]:
    """Subgoals as the expert reads them: (action, target, receptacle), their wording left out."""
    return [(s.action, s.target, s.receptacle) for s in subgoals]


def build(params: SapienEnvParams, context: BuildContext) -> SapienEnvironment:
    """Factory of the ``sapien`` environment."""
    cap_render_threads(context.threads)
    return SapienEnvironment(params)

