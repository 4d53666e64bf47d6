"""Reproducible splits: episode generation from seeds, expert verification and episode files.

Seeds (our choice, ALFRED's five splits; docs/environment.md, "Evaluation protocol"):

* ``train`` episode k: layout seed k mod 200 (a pool of 200 layouts), object seed k;
* ``valid_seen`` episode k: a train layout (seed 7k mod 200) with object seed 500000 + k,
  so the scene is known but the placements and the task are new;
* ``test_seen`` episode k: a train layout (seed 13k mod 200) with object seed 2000000 + k;
* ``valid_unseen`` episode k: layout and object seed 1000000 + k;
* ``test_unseen`` episode k: layout and object seed 3000000 + k;
* ``custom``: layout and object seed ``seed_start + k``.

Attempt a (of MAX_ATTEMPTS) at an episode uses layout shift a // 3 (the next layout of the train
pool; + 100003 per shift for the unseen splits) and adds 7777777·a to the object seed. So for
fewer than MAX_EPISODES episodes and any shift up to MAX_ATTEMPTS, valid_unseen's layout seeds
stay below 1000000 + MAX_EPISODES + 100003·12 < 3000000: the unseen pools never meet each other
or train, and no object seed repeats across splits.

The room count of a layout is drawn from its seed within the rooms range; the task type of
episode k is ``task_types[k % len(task_types)]`` whatever its attempts do, so 200 episodes of
the 8 types hold 25 of each. A candidate episode is kept only if the expert, run in the real
simulator, reaches all its goal conditions; its action count is L*. The instructions of the
seen splits (``SEEN_SPLITS``) never use the reserved phrasings of :mod:`.instructions`.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
import os
import random
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import step_framework
from step_framework.types import EpisodeSpec, Subgoal

from . import layout as layout_mod
from .expert import CameraSpec, Expert, geodesic_to, within_of
from .params import DEFAULT_SIZES, SEEN_SPLITS, SapienEnvParams, SimConfig
from .sim import Simulator
from .tasks import OBJECTNAV_SUCCESS_M, Task, TaskGenerator, condition_names, goal_conditions, instruction_texts
from .world import AgentState, World

FORMAT_VERSION = 1
MAX_ATTEMPTS = 12
#: Most episodes a named split may have (keeps the seed ranges of the splits apart).
MAX_EPISODES = 500_000
#: Laps of the split tried for an episode none of whose attempts can be solved (see build_split).
MAX_LAPS = 3
#: Layout seed step of an unseen split's next layout (``shift``).
LAYOUT_SHIFT = 100_003
#: Object seed step of the next attempt at an episode.
ATTEMPT_OBJECT_STEP = 7_777_777
#: Seen splits: (multiplier of k in the train pool, object seed base).
SEEN_SEEDS = {"train": (1, 0), "valid_seen": (7, 500_000), "test_seen": (13, 2_000_000)}
#: Unseen splits: their layout (and object) seed base.
UNSEEN_SEEDS = {"valid_unseen": 1_000_000, "test_unseen": 3_000_000}


@dataclass(frozen=True)
class SplitConfig:
    """What determines a split's episodes (its cache key)."""

    split: str
    episodes: int
    seed_start: int
    task_types: tuple[str, ...]
    rooms_min: int
    rooms_max: int
    pitch: float
    max_expert_steps: int
    sim: SimConfig

    @classmethod
    def from_params(cls, params: SapienEnvParams) -> SplitConfig:
        """The split the environment's params ask for (``episodes`` defaults per split)."""
        return cls(
            split=params.split,
            episodes=params.episodes or DEFAULT_SIZES[params.split],
            seed_start=params.seed_start,
            task_types=tuple(params.task_types),
            rooms_min=params.rooms_min,
            rooms_max=params.rooms_max,
            pitch=params.pitch,
            max_expert_steps=params.max_expert_steps,
            sim=params.sim_config(),
        )

    def key(self) -> str:
        """Changes with the config and with the code that generates episodes (stale files are
        never reused after the generator changes)."""
        blob = json.dumps({**self.__dict__, "sim": self.sim.__dict__, "v": FORMAT_VERSION, "code": _code_hash()},
                          sort_keys=True, default=list)
        return hashlib.sha1(blob.encode()).hexdigest()[:12]

    def n_train(self) -> int:
        return DEFAULT_SIZES["train"]


#: Where the code of generation lives: top-level package (one name, no dots) -> its folder.
CODE_ROOTS: tuple[tuple[str, Path], ...] = (
    ("step_plugins", Path(__file__).parent.parent),
    ("step_framework", Path(step_framework.__file__).parent),
)


def _module_file(name: str, roots: tuple[tuple[str, Path], ...]) -> Path | None:
    for package, folder in roots:
        if name == package or name.startswith(package + "."):
            path = folder.joinpath(*name.split(".")[1:])
            for candidate in (path.with_suffix(".py"), path / "__init__.py"):
                if candidate.is_file():
                    return candidate
    return None


def _imported(name: str, is_package: bool, source: str) -> set[str]:
    """Module names ``source`` (module ``name``) imports, with their parent packages."""
    package = name if is_package else name.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1]) if node.level else ""
            module = ".".join(p for p in (base, node.module or "") if p)
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)  # submodules, if any
    parents = {".".join(n.split(".")[:i]) for n in names for i in range(1, n.count(".") + 1)}
    return names | parents


def code_files(roots: tuple[tuple[str, Path], ...] = CODE_ROOTS) -> dict[str, Path]:
    """Every module of this package and, transitively, the modules of ``roots`` they import:
    the code that generation and verification run (module name -> file)."""
    init = _module_file(__package__, roots)
    assert init is not None, __package__
    todo = [f"{__package__}.{p.stem}" if p.stem != "__init__" else __package__
            for p in sorted(init.parent.glob("*.py"))]
    found: dict[str, Path] = {}
    while todo:
        name = todo.pop()
        path = _module_file(name, roots)
        if name in found or path is None:
            continue
        found[name] = path
        todo.extend(_imported(name, path.name == "__init__.py", path.read_text()))
    return dict(sorted(found.items()))


@functools.lru_cache(maxsize=None)
def _code_hash(roots: tuple[tuple[str, Path], ...] = CODE_ROOTS) -> str:
    digest = hashlib.sha1()
    for name, path in code_files(roots).items():
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:12]


def seeds_for(config: SplitConfig, k: int, shift: int = 0) -> tuple[int, int]:
    """(layout seed, object seed) of episode k; ``shift`` moves to another layout of the same
    pool when the first cannot hold the task (e.g. no kitchen for a heating task)."""
    if config.split in SEEN_SEEDS or config.split in UNSEEN_SEEDS:
        if not 0 <= k < MAX_EPISODES:
            raise ValueError(f"episode {k} of split {config.split!r}: a named split holds at most {MAX_EPISODES}")
    if config.split in SEEN_SEEDS:
        step, base = SEEN_SEEDS[config.split]
        return (step * k + shift) % config.n_train(), base + k
    base = UNSEEN_SEEDS.get(config.split, config.seed_start)
    return base + k + LAYOUT_SHIFT * shift, base + k


def attempt_seeds(config: SplitConfig, k: int, attempt: int) -> tuple[int, int]:
    """(layout seed, object seed) of attempt ``attempt`` at episode k."""
    layout_seed, object_seed = seeds_for(config, k, attempt // 3)
    return layout_seed, object_seed + attempt * ATTEMPT_OBJECT_STEP


def rooms_for(config: SplitConfig, layout_seed: int) -> int:
    return random.Random(layout_seed * 31 + 7).randint(config.rooms_min, config.rooms_max)


def start_pose(layout: layout_mod.Layout, rng: random.Random, pitch: float) -> AgentState:
    """A random free lattice point, facing open floor (at least 5 free steps ahead when possible)."""
    grid = layout.free_lattice()
    free = np.argwhere(grid)
    r, c = free[rng.randrange(len(free))]
    runs = {}
    for heading, (dr, dc) in ((0, (0, 1)), (90, (1, 0)), (180, (0, -1)), (270, (-1, 0))):
        n = 0
        while 0 <= r + (n + 1) * dr < grid.shape[0] and 0 <= c + (n + 1) * dc < grid.shape[1] and grid[r + (n + 1) * dr, c + (n + 1) * dc]:
            n += 1
        runs[heading] = n
    open_headings = [h for h, n in runs.items() if n >= 5] or [max(runs, key=lambda h: (runs[h], -h))]
    return AgentState(float(c) * layout_mod.GRID, float(r) * layout_mod.GRID, float(rng.choice(open_headings)), pitch)


def run_expert(sim: Simulator, expert: Expert, max_steps: int) -> list[dict[str, Any]]:
    """Drive ``sim`` with ``expert`` until it stops; the executed actions with the pose after each."""
    actions = []
    for _ in range(max_steps):
        action = expert.next_action()
        if action is None:
            break
        result = sim.step(action)
        expert.notify(action, result.success)
        a = sim.world.agent
        actions.append({"name": action.name, "object_id": action.object_id, "success": result.success,
                        "pose": [a.x, a.y, a.heading, a.pitch]})
    return actions


@dataclass(frozen=True)
class Candidate:
    """One attempt at episode k: its apartment, start pose and task, before the expert tries it."""

    layout_seed: int
    object_seed: int
    n_rooms: int
    layout: layout_mod.Layout
    start: AgentState
    world: World
    task: Task
    #: The attempt's generator: it drew the start pose and the task, and draws the instructions.
    rng: random.Random


def draw_candidate(config: SplitConfig, k: int, attempt: int) -> Candidate | None:
    """Attempt ``attempt`` at episode k, or None when it has no feasible task or one whose goal is
    (partly) met before the agent acts."""
    task_type = config.task_types[k % len(config.task_types)]
    layout_seed, obj_seed = attempt_seeds(config, k, attempt)
    n_rooms = rooms_for(config, layout_seed)
    layout = layout_mod.generate(layout_seed, n_rooms, obj_seed)
    rng = random.Random(f"{config.split}:{k}:{attempt}")
    start = start_pose(layout, rng, config.pitch)
    world = World.from_layout(layout, AgentState(start.x, start.y, start.heading, start.pitch))
    task = TaskGenerator(world, rng).generate(task_type)
    if task is None or goal_conditions(world, task.task_type, task.slots)[0] > 0:
        return None
    return Candidate(layout_seed, obj_seed, n_rooms, layout, start, world, task, rng)


def camera_spec(sim: SimConfig) -> CameraSpec:
    """The expert's view of the simulation's camera."""
    return CameraSpec(sim.width, sim.height, sim.hfov_deg, sim.eye_height)


def verified_expert_actions(config: SplitConfig, candidate: Candidate) -> list[dict[str, Any]] | None:
    """The expert's actions solving the candidate in the real simulator, or None when the rendered
    goal is already met or the expert does not reach every goal condition."""
    task, start = candidate.task, candidate.start
    sim = Simulator(candidate.layout, AgentState(start.x, start.y, start.heading, start.pitch), config.sim)
    if goal_conditions(sim.world, task.task_type, task.slots)[0] > 0:  # rendered check (ObjectNav)
        sim.close()
        return None
    expert = Expert(sim.world, task.task_type, task.subgoals, task.subgoal_ids, camera_spec(config.sim),
                    config.sim.rotate_step_deg)
    expert_actions = run_expert(sim, expert, config.max_expert_steps)
    met, total = goal_conditions(sim.world, task.task_type, task.slots)
    sim.close()
    if expert.failed or met < total or not all(a["success"] for a in expert_actions):
        return None
    return expert_actions


def objectnav_shortest_path_m(config: SplitConfig, candidate: Candidate) -> float | None:
    """Geodesic lattice distance (m) from the start to the success region: the free lattice
    points within ``OBJECTNAV_SUCCESS_M`` (floor distance) of any target instance.

    The region does not also require the target to be visible from the point: the visibility we
    can test offline (the expert's sampled rays) is an approximation of the rendered pixel count
    that success reads, and a point it wrongly excluded would make ℓ longer than a successful
    path. Without that filter the region holds every point where a stop can succeed, so ℓ is a
    lower bound of every successful path (agents move on the same 4-connected lattice)."""
    layout, task, start = candidate.layout, candidate.task, candidate.start
    iids = [i.iid for i in layout.instances.values() if i.category == task.slots["obj"]]
    region = within_of(candidate.world, iids, OBJECTNAV_SUCCESS_M + 1e-6)  # float slack: a superset
    r0, c0 = int(round(start.y / layout_mod.GRID)), int(round(start.x / layout_mod.GRID))
    return geodesic_to(layout, (r0, c0), region)


def shortest_path_m(config: SplitConfig, candidate: Candidate, expert_actions: list[dict[str, Any]],
                    verify: bool) -> float | None:
    """The episode's shortest path for SPL: ObjectNav's geodesic to its success region; None for
    the ALFRED types (SPL is defined for navigation; their path efficiency is PLW-SR/GC, and the
    core reads a set ``shortest_path_m`` as "this is a navigation episode")."""
    if candidate.task.task_type == "objectnav":
        return objectnav_shortest_path_m(config, candidate)
    return None


def episode_info(candidate: Candidate, template: int, expert_actions: list[dict[str, Any]]) -> dict[str, Any]:
    """The episode's ``info``: how to rebuild its scene and task, and the expert's record."""
    task, start = candidate.task, candidate.start
    return {
        "layout_seed": candidate.layout_seed,
        "object_seed": candidate.object_seed,
        "n_rooms": candidate.n_rooms,
        "room_types": [r.kind for r in candidate.layout.rooms],
        "start": [start.x, start.y, start.heading, start.pitch],
        "task": task.to_info(),
        "goal_conditions": condition_names(task.task_type, task.slots),
        "template": template,
        "expert_actions": expert_actions,
    }


def episode_spec(config: SplitConfig, k: int, candidate: Candidate, expert_actions: list[dict[str, Any]],
                 verify: bool, index: int | None = None) -> EpisodeSpec:
    """Episode k from a (verified, when ``verify``) candidate, its instructions drawn."""
    task = candidate.task
    goal, steps, template = instruction_texts(task, candidate.rng, allow_reserved=config.split not in SEEN_SPLITS)
    info = episode_info(candidate, template, expert_actions)
    shortest = shortest_path_m(config, candidate, expert_actions, verify)
    subgoals = tuple(Subgoal(a, t, r, text) for (a, t, r), text in zip(task.subgoals, steps))
    return EpisodeSpec(
        episode_id=f"{config.split}-{k if index is None else index:04d}",
        task_type=task.task_type,
        instruction=goal,
        subgoals=subgoals,
        expert_length=len(expert_actions) if verify else None,
        shortest_path_m=shortest,
        seed=(candidate.layout_seed * 1_000_003 + candidate.object_seed) % (2**31),
        info=info,
        step_instructions=tuple(steps),
        scene_id=f"layout-{candidate.layout_seed}",
    )


def make_episode(config: SplitConfig, k: int, verify: bool = True, index: int | None = None) -> EpisodeSpec | None:
    """Episode k of the split: the first of up to MAX_ATTEMPTS candidates that is feasible and (when
    ``verify``) solved by the expert in the simulator, or None if none is. ``index`` names the
    episode when k is a later lap's stand-in (see :func:`build_split`)."""
    for attempt in range(MAX_ATTEMPTS):
        candidate = draw_candidate(config, k, attempt)
        if candidate is None:
            continue
        expert_actions: list[dict[str, Any]] = []
        if verify:
            verified = verified_expert_actions(config, candidate)
            if verified is None:
                continue
            expert_actions = verified
        return episode_spec(config, k, candidate, expert_actions, verify, index)
    return None


def lap_stride(config: SplitConfig) -> int:
    """How far a stand-in episode lies from the one it replaces: the split's size rounded up to
    a whole cycle of task types, so the stand-in has the same task type."""
    return config.episodes + (-config.episodes) % len(config.task_types)


def build_split(config: SplitConfig, verify: bool = True) -> list[EpisodeSpec]:
    """All episodes of a split. Episode k with no solvable attempt is stood in for by episode
    k + stride of the same task type (up to MAX_LAPS laps), under k's id, so a split keeps its
    size and its per-type counts; only then is it skipped."""
    out = []
    for k in range(config.episodes):
        for lap in range(MAX_LAPS):
            spec = make_episode(config, k + lap * lap_stride(config), verify, index=k)
            if spec is not None:
                out.append(spec)
                break
    return out


def load_or_build(config: SplitConfig, directory: Path | None, verify: bool = True) -> list[EpisodeSpec]:
    """The split from its episode file in ``directory`` (written on first use), or built in memory."""
    if directory is None:
        return build_split(config, verify)
    path = directory / f"{config.split}-{config.key()}{'' if verify else '-unverified'}.jsonl"
    if path.exists():
        with path.open() as f:
            return [EpisodeSpec.from_dict(json.loads(line)) for line in f if line.strip()]
    episodes = build_split(config, verify)
    directory.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")  # concurrent writers never share a temp file
    with tmp.open("w") as f:
        for spec in episodes:
            f.write(json.dumps(spec.to_dict(), sort_keys=True) + "\n")
    tmp.replace(path)
    return episodes
