"""How often a task decomposer gets an episode's key interactions right, against the ground truth.

Plays the evaluator (it reads the split files and the environment's reserved phrasings, which
no stage may): for each episode it compares the decomposer's pickup, put, toggle and slice
subgoals, with their objects and receptacles, in order, to those of the episode's ground-truth
subgoals, and prints how many of the split's episodes agree, for

- ``rules-leaky``: `rules` with the vocabulary as it is (every phrase, the reserved ones too);
- ``rules-honest``: `rules` fed the vocabulary without the reserved phrases, its word lists
  without the words only reserved templates use, and no reading of a leading "microwave"
  (a reserved template's; simulated here by starting every instruction with "please");
- ``wordnet``: the `wordnet` decomposer under the same honest conditions;
- ``oracle``: the ground truth itself (always all).

Episodes are the environment's own episode file when it is cached (the verified split), else
the split's candidates drawn without the expert's check in the simulator (fast, no SAPIEN;
``--verify`` builds the verified split instead, minutes per split on this machine).
Tune on train and valid splits; quote test numbers once.

    .venv/bin/python benchmarks/decomposer.py [--splits valid_unseen test_unseen] [--episodes 200] [--show 20]
"""

from __future__ import annotations

import argparse
import dataclasses
import re
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager

from step_plugins.planning import language
from step_plugins.planning.decomposers import RulesDecomposer
from step_plugins.planning.language import Lexicon
from step_plugins.planning.params import RulesParams, WordNetParams
from step_plugins.planning.wordnet_decomposer import build_wordnet
from step_plugins.sapien_env import instructions
from step_plugins.sapien_env.params import SapienEnvParams
from step_plugins.sapien_env.phrases import RESERVED_PHRASES
from step_plugins.sapien_env.splits import SplitConfig, build_split, load_or_build
from step_plugins.sapien_env.vocabulary import VOCABULARY

from step_framework.types import EpisodeSpec, Subgoal
from step_framework.vocabulary import Vocabulary

#: Subgoal actions compared (navigation, open and close are how, not what).
KEY_ACTIONS = frozenset({"pickup", "put", "toggle_on", "toggle_off", "slice"})
#: The word lists of :mod:`step_plugins.planning.language` that the honest setting filters.
WORD_LISTS = ("HEAT_WORDS", "COOL_WORDS", "CLEAN_WORDS", "LOOK_WORDS", "TWO_WORDS", "SLICE_WORDS", "PUT_WORDS",
              "WITH_WORDS")

Key = tuple[tuple[str, str | None, str | None], ...]


def key_interactions(subgoals: Sequence[Subgoal]) -> Key:
    """The (action, target, receptacle) of each key interaction, in order."""
    return tuple((s.action, s.target, s.receptacle) for s in subgoals if s.action in KEY_ACTIONS)


def honest_vocabulary(vocabulary: Vocabulary = VOCABULARY) -> Vocabulary:
    """The vocabulary without the phrases reserved for the unseen splits."""
    return dataclasses.replace(vocabulary, phrases={p: c for p, c in vocabulary.phrases.items()
                                                     if p not in RESERVED_PHRASES})


def _words(templates: Sequence[str]) -> set[str]:
    return {w for t in templates for w in re.sub(r"\{[a-z_]+\}", " ", t.lower()).replace(",", " ")
            .replace(".", " ").split()}


def reserved_only_words() -> frozenset[str]:
    """Words that occur in reserved templates and in no other template."""
    every = [t for group in (*instructions.GOAL_TEMPLATES.values(), *instructions.STEP_TEMPLATES.values())
             for t in group]
    reserved = [t for t in every if t in instructions.RESERVED_TEMPLATES]
    return frozenset(_words(reserved) - _words([t for t in every if t not in instructions.RESERVED_TEMPLATES]))


@contextmanager
def honest_word_lists() -> Iterator[frozenset[str]]:
    """The parser's word lists without entries that use a reserved-only word, for the block."""
    banned = reserved_only_words()
    keep = {name: getattr(language, name) for name in (*WORD_LISTS, "STEP_VERBS")}
    try:
        for name in WORD_LISTS:
            setattr(language, name, tuple(w for w in keep[name] if not set(w.split()) & banned))
        language.STEP_VERBS = tuple((a, tuple(v for v in verbs if not set(v.split()) & banned))
                                    for a, verbs in keep["STEP_VERBS"])
        yield banned
    finally:
        for name, value in keep.items():
            setattr(language, name, value)


def episodes(split: str, n: int, verify: bool, candidates: bool = False) -> tuple[list[EpisodeSpec], bool]:
    """The split's ``n`` episodes and whether they are the verified ones: the environment's episode
    file when it is cached (unless ``candidates``), else built (verified only with ``verify``)."""
    params = SapienEnvParams(split=split, episodes=n)
    config, directory = SplitConfig.from_params(params), params.cache_dir()
    cached = directory is not None and (directory / f"{split}-{config.key()}.jsonl").exists()
    if verify or (cached and not candidates):
        return load_or_build(config, directory, verify=True), True
    return build_split(config, verify=False), False


class _Context:
    """The least a decomposer factory reads: the vocabulary."""

    def __init__(self, vocabulary: Vocabulary) -> None:
        self._vocabulary = vocabulary

    def vocabulary(self) -> Vocabulary:
        return self._vocabulary


Decompose = Callable[[EpisodeSpec, str], list[Subgoal]]


def _public(spec: EpisodeSpec, instruction: str) -> EpisodeSpec:
    """What a stage is shown of an episode: its instructions (the goal one as given)."""
    return EpisodeSpec("e", "unknown", instruction, step_instructions=spec.step_instructions)


def decomposers(steps: bool = False) -> dict[str, tuple[Callable[[], Decompose], bool]]:
    """name -> (a builder of (episode, goal text) -> subgoals, whether the honest setting applies);
    with ``steps`` the decomposers parse the step-by-step sentences."""
    def rules(vocabulary: Vocabulary) -> Decompose:
        stage = RulesDecomposer(RulesParams(use_step_instructions=steps), Lexicon(vocabulary))
        return lambda spec, text: stage.decompose(_public(spec, text))

    def wordnet() -> Decompose:
        params = WordNetParams(use_step_instructions=steps)
        stage = build_wordnet(params, _Context(honest_vocabulary()))  # type: ignore[arg-type]
        return lambda spec, text: stage.decompose(_public(spec, text))

    return {"rules-leaky": (lambda: rules(VOCABULARY), False),
            "rules-honest": (lambda: rules(honest_vocabulary()), True),
            "wordnet": (wordnet, True)}


def measure(specs: Sequence[EpisodeSpec], show: int, steps: bool = False) -> dict[str, int]:
    """Episodes whose key interactions agree with the ground truth, per decomposer."""
    truth = [key_interactions(s.subgoals) for s in specs]
    agree = {}
    for name, (builder, honest) in decomposers(steps).items():
        if honest:
            with honest_word_lists():
                decompose = builder()
                got = [key_interactions(decompose(s, "please " + s.instruction)) for s in specs]
        else:
            decompose = builder()
            got = [key_interactions(decompose(s, s.instruction)) for s in specs]
        agree[name] = sum(g == t for g, t in zip(got, truth))
        misses = [(s.instruction, g, t) for s, g, t in zip(specs, got, truth) if g != t]
        for text, g, t in misses[:show] if name == "wordnet" else ():
            print(f"  miss: {text!r}\n    got  {g}\n    want {t}")
    agree["oracle"] = sum(key_interactions(s.subgoals) == t for s, t in zip(specs, truth))
    return agree


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--splits", nargs="+", default=["valid_unseen"])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--verify", action="store_true", help="the verified split (runs the expert in SAPIEN)")
    parser.add_argument("--candidates", action="store_true", help="unverified candidates even when the split is cached")
    parser.add_argument("--steps", action="store_true", help="parse the step-by-step sentences (use_step_instructions)")
    parser.add_argument("--show", type=int, default=0, help="wordnet misses to print per split")
    args = parser.parse_args()
    print(f"reserved-only template words: {', '.join(sorted(reserved_only_words()))}")
    for split in args.splits:
        specs, verified = episodes(split, args.episodes, args.verify, args.candidates)
        agree = measure(specs, args.show, args.steps)
        gap = agree["oracle"] - agree["rules-honest"]
        closed = (agree["wordnet"] - agree["rules-honest"]) / gap if gap else 1.0
        print(f"{split}{' steps' if args.steps else ''} ({len(specs)} episodes{'' if verified else ', unverified candidates'}): "
              + " ".join(f"{name}={n}" for name, n in agree.items()) + f" gap_closed={closed:.0%}")


if __name__ == "__main__":
    main()
