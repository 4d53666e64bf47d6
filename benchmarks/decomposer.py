"""How often a task decomposer's key interactions agree with the ground truth, per split.

A decomposition agrees with an episode when its key interactions (pickup, put, toggle_on,
toggle_off and slice, each with its target and receptacle, in order) are exactly those of the
episode's ground-truth subgoals; navigation and the opening and closing of containers are left
out (the instruction never says an object starts in a closed cabinet). Prints one line per
split::

    decomposer=rules split=test_unseen episodes=200 agree=<n> agree_pct=<x> failed=<n> [reserved_agree=<n>/<m>]

``failed`` counts episodes given no subgoals. Where the split draws from the reserved phrasings,
``reserved_agree`` counts the agreement on the episodes whose goal sentence uses one.

With ``--runs``, each run folder's episodes (its ``results.jsonl``) are split by whether the
decomposer agreed on them, one line per run::

    run=<folder> agree_sr=<successes>/<episodes> disagree_sr=<successes>/<episodes>

so that a planner is compared on the episodes whose subgoals were right (a planner seldom solves
an episode whose subgoals name the wrong objects). Give it the split and ``--episodes`` the
runs used.

This script plays the evaluator: it reads the split files (the environment's ``episodes()``,
built and cached on first use) to compare. The decomposer is built the way the runner builds
it: a stage that is not privileged gets the public vocabulary and each episode's public part.

    .venv/bin/python benchmarks/decomposer.py [--decomposer rules] [--splits test_unseen valid_unseen train]
    .venv/bin/python benchmarks/decomposer.py --splits valid_unseen --episodes 100 --runs runs/a runs/b
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import NoReturn

from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_framework.types import EpisodeSpec, Subgoal
from step_plugins.sapien_env.environment import SapienEnvironment
from step_plugins.sapien_env.params import SapienEnvParams

#: The subgoal actions compared (the ones that change the world).
KEY_ACTIONS = frozenset({"pickup", "put", "toggle_on", "toggle_off", "slice"})


def key_interactions(subgoals: Iterable[Subgoal]) -> list[tuple[str, str | None, str | None]]:
    """The world-changing steps of a decomposition, with their objects, in order."""
    return [(s.action, s.target, s.receptacle if s.action == "put" else None) for s in subgoals
            if s.action in KEY_ACTIONS]


def uses_reserved_wording(episode: EpisodeSpec) -> bool:
    """Whether the goal sentence uses a reserved template or phrase (the evaluator may know)."""
    from step_plugins.sapien_env import instructions, phrases

    text = " " + " ".join("".join(c if c.isalnum() else " " for c in episode.instruction.lower()).split()) + " "
    if any(f" {p} " in text for p in phrases.RESERVED_PHRASES):
        return True
    index = episode.info.get("template")
    if index is None or episode.task_type not in instructions.GOAL_TEMPLATES:
        return False
    return instructions.GOAL_TEMPLATES[episode.task_type][int(index)] in instructions.RESERVED_TEMPLATES


def build_decomposer(name: str, environment: SapienEnvironment, plugins_modules: Sequence[str] = ()):
    """The registered task decomposer ``name``, built as the runner builds it; and whether it is privileged."""
    plugins = load_plugins(plugins_modules)
    spec = plugins.stages.get("task_decomposer", name)
    vocabulary = environment.vocabulary()
    if not spec.privileged and hasattr(vocabulary, "public"):  # (before the held-out field: the whole record)
        vocabulary = vocabulary.public()
    context = BuildContext(seed=0, recipe_name="benchmark", stage_types={"task_decomposer": name},
                           environment_vocabulary=vocabulary,
                           stages={"environment": environment} if spec.privileged else {})
    return spec.build(spec.params(), context), spec.privileged


def measure(name: str, split: str, episodes: int | None = None) -> dict[str, object]:
    """Agreement of decomposer ``name`` with the ground truth over ``split``."""
    params = SapienEnvParams(split=split) if episodes is None else SapienEnvParams(split=split, episodes=episodes)
    environment = SapienEnvironment(params)
    decomposer, privileged = build_decomposer(name, environment)
    agree = failed = reserved = reserved_agree = 0
    split_episodes = environment.episodes()
    agreed: dict[str, bool] = {}
    for episode in split_episodes:
        got = decomposer.decompose(episode if privileged else episode.public())
        same = key_interactions(got) == key_interactions(episode.subgoals)
        agreed[episode.episode_id] = same
        agree += same
        failed += not got
        if uses_reserved_wording(episode):
            reserved += 1
            reserved_agree += same
    return {"decomposer": name, "split": split, "episodes": len(split_episodes), "agree": agree,
            "agree_pct": round(100.0 * agree / max(1, len(split_episodes)), 1), "failed": failed,
            "reserved": reserved, "reserved_agree": reserved_agree, "agreed": agreed}


def split_by_agreement(run: Path, agreed: dict[str, bool]) -> dict[bool, tuple[int, int]]:
    """(successes, episodes) of a run folder's episodes, by whether the decomposer agreed; a
    folder without results, or with an episode the split measured does not have, exits 2."""
    path = run / "results.jsonl"
    if not path.is_file():
        _user_error(f"--runs: {path} does not exist; name a run folder that step-run wrote")
    successes, episodes = {True: 0, False: 0}, {True: 0, False: 0}
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.strip():
            continue
        result = json.loads(line)
        if result["episode_id"] not in agreed:
            _user_error(f"--runs: {path}: episode {result['episode_id']} is not in the split measured; "
                        f"give --splits and --episodes as the run had them")
        key = agreed[result["episode_id"]]
        successes[key] += bool(result["success"])
        episodes[key] += 1
    return {key: (successes[key], episodes[key]) for key in (True, False)}


def _user_error(message: str) -> NoReturn:
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decomposer", default="rules", help="a registered task_decomposer (default: rules)")
    parser.add_argument("--splits", nargs="+", default=["test_unseen", "valid_unseen", "train"])
    parser.add_argument("--episodes", type=int, default=None, help="episodes per split (default: the split's size)")
    parser.add_argument("--runs", nargs="*", type=Path, default=[], help="run folders of the (one) split: their SR "
                                                                          "where the decomposer agreed and where not")
    args = parser.parse_args(argv)
    if args.runs and len(args.splits) != 1:
        parser.error("--runs needs exactly one split (--splits NAME)")
    for split in args.splits:
        row = measure(args.decomposer, split, args.episodes)
        tail = f" reserved_agree={row['reserved_agree']}/{row['reserved']}" if row["reserved"] else ""
        print(f"decomposer={row['decomposer']} split={row['split']} episodes={row['episodes']} agree={row['agree']} "
              f"agree_pct={row['agree_pct']} failed={row['failed']}{tail}", flush=True)
        for run in args.runs:
            by = split_by_agreement(run, row["agreed"])
            print(f"run={run} agree_sr={by[True][0]}/{by[True][1]} disagree_sr={by[False][0]}/{by[False][1]}", flush=True)


if __name__ == "__main__":
    main()
