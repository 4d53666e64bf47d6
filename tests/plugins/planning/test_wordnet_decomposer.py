"""The wordnet decomposer: words the vocabulary never lists, read through WordNet, honestly.

Every test runs against an honest vocabulary (the environment's without its reserved phrases),
the vocabulary a non-privileged stage receives.
"""

from __future__ import annotations

import ast
import random
import re
import tokenize
from pathlib import Path

import pytest
from step_plugins.planning.decomposers import RulesDecomposer
from step_plugins.planning.language import Lexicon
from step_plugins.planning.params import RulesParams
from step_plugins.sapien_env import instructions as I
from step_plugins.sapien_env import vocabulary as V
from step_plugins.sapien_env.phrases import RESERVED_PHRASES

from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_framework.types import EpisodeSpec

from .test_rules import _slots

pytest.importorskip("nltk")
if not Path("/usr/share/wordnet/index.sense").is_file():
    pytest.skip("WordNet data missing: apt-get install wordnet-base wordnet-sense-index", allow_module_level=True)

HONEST = V.VOCABULARY.public()  # what the runner hands a stage that is not privileged
STAGE_MODULES = ("wordnet_decomposer.py", "wordnet_words.py", "wordnet_data.py")
PLANNING = Path(__file__).parents[3] / "plugins" / "planning"


@pytest.fixture(scope="module")
def decomposer():
    spec = load_plugins().stages.get("task_decomposer", "wordnet")
    return spec.build(spec.params(), BuildContext(seed=0, environment_vocabulary=HONEST))


def keys(decomposer, text: str) -> list[tuple[str, str | None, str | None]]:
    return [(s.action, s.target, s.receptacle) for s in decomposer.decompose(EpisodeSpec("e", "unknown", text))
            if s.action in ("pickup", "put", "toggle_on", "slice")]


@pytest.mark.parametrize(("words", "category"), [
    ("ice chest", "Fridge"), ("lounge", "Sofa"), ("divan", "Sofa"), ("kitchen cabinet", "Cabinet"),
    ("bureau", "Dresser"), ("carpeting", "Carpet"), ("bathing tub", "Bathtub"),
    ("dustbin", "GarbageCan"), ("wastebin", "GarbageCan"), ("escritoire", "Desk"),
])
def test_receptacles_the_vocabulary_never_lists(decomposer, words, category):
    assert words not in HONEST.phrases  # the test is about words the stage has never seen
    assert keys(decomposer, f"Put the apple on the {words}.") == [("pickup", "Apple", None),
                                                                  ("put", "Apple", category)]


@pytest.mark.parametrize(("words", "category"), [
    ("statuette", "Statue"), ("ticker", "Watch"), ("cellular telephone", "CellPhone"), ("volume", "Book"),
    ("textile", "Cloth"), ("charge card", "CreditCard"), ("tater", "Potato"), ("white potato", "Potato"),
    ("breadstuff", "Bread"), ("telly", "Television"),
])
def test_objects_the_vocabulary_never_lists(decomposer, words, category):
    assert words not in HONEST.phrases
    assert keys(decomposer, f"Put a {words} in the drawer.") == [("pickup", category, None),
                                                                ("put", category, "Drawer")]


def test_plurals_of_unseen_words(decomposer):
    got = keys(decomposer, "Put two statuettes on the divan.")
    assert got == [("pickup", "Statue", None), ("put", "Statue", "Sofa")] * 2
    got = keys(decomposer, "Put two taters on the divan.")
    assert got == [("pickup", "Potato", None), ("put", "Potato", "Sofa")] * 2


def test_the_head_noun_names_the_object(decomposer):
    assert keys(decomposer, "Put a big blue mug in the plastic box.") == [("pickup", "Mug", None),
                                                                           ("put", "Mug", "Box")]
    assert keys(decomposer, "Put a plastic box on the table.") == [("pickup", "Box", None),
                                                                    ("put", "Box", "DiningTable")]


def test_unseen_verbs_become_known_ones(decomposer):
    # A leading "microwave" is a category the lexicon knows; as the verb it is, it means cook.
    heat = decomposer.read("Microwave a potato and set it on the counter.")
    assert heat.text.startswith("cook a potato and ")
    assert heat.task is not None and (heat.task.task_type, heat.task.obj, heat.task.recep) == (
        "pick_heat_then_place_in_recep", "Potato", "CounterTop")
    cool = decomposer.read("Put a frozen tomato on the divan.")  # WordNet's "freeze": the parser's cooling
    assert cool.task is not None and (cool.task.task_type, cool.task.obj, cool.task.recep) == (
        "pick_cool_then_place_in_recep", "Tomato", "Sofa")


def test_nouns_are_not_read_as_verbs(decomposer):
    # "lounge" and "settle" are verbs in WordNet too; after an article they name the sofa.
    assert decomposer.read("Put the pillow on the lounge.").text == "put the pillow on the sofa"
    assert keys(decomposer, "Put the pillow on the settle.") == [("pickup", "Pillow", None), ("put", "Pillow", "Sofa")]


def test_step_sentences_are_rewritten_too():
    spec = load_plugins().stages.get("task_decomposer", "wordnet")
    stage = spec.build(spec.params().model_copy(update={"use_step_instructions": True}),
                       BuildContext(seed=0, environment_vocabulary=HONEST))
    steps = ("Walk to the lounge.", "Pick up the statuette.", "Go to the kitchen cabinet.",
             "Put the statuette in the kitchen cabinet.")
    episode = EpisodeSpec("e", "unknown", "Whatever the goal says.", step_instructions=steps)
    got = [(s.action, s.target, s.receptacle, s.text) for s in stage.decompose(episode)]
    assert got == [("navigate", "Sofa", None, steps[0]), ("pickup", "Statue", None, steps[1]),
                   ("navigate", "Cabinet", None, steps[2]), ("put", "Statue", "Cabinet", steps[3])]
    unreadable = EpisodeSpec("e", "unknown", "Put the statuette on the lounge.", step_instructions=("Hum a tune.",))
    assert [(s.action, s.target) for s in stage.decompose(unreadable)][-1] == ("put", "Statue")  # the goal, then


@pytest.mark.parametrize("text", ["", "Sing me a song.", "zxqv blorp wug.", "!!!"])
def test_text_it_cannot_read_fails_cleanly(decomposer, text):
    reading = decomposer.read(text)
    assert reading.task is None and reading.reason
    assert decomposer.decompose(EpisodeSpec("e", "unknown", text)) == []


@pytest.mark.parametrize("task", I.TASK_TYPES)
def test_train_phrasings_read_as_the_rules_parser_reads_them(decomposer, task):
    rules = RulesDecomposer(RulesParams(), Lexicon(HONEST))
    rng = random.Random(task)
    for _ in range(40):
        text, _ = I.goal_instruction(task, _slots(task, rng), rng, allow_reserved=False)
        episode = EpisodeSpec("e", "unknown", text)
        assert decomposer.decompose(episode) == rules.decompose(episode), text


def test_lookups_are_cached_and_deterministic(decomposer):
    words = decomposer.canonicaliser.words
    first = [decomposer.read("Put the statuette on the lounge.").text for _ in range(3)]
    assert len(set(first)) == 1
    assert words.category.cache_info().hits > 0


def _template_words(templates) -> set[str]:
    return {w for t in templates for w in re.findall(r"[a-z]+", re.sub(r"\{[a-z_]+\}", " ", t.lower()))}


def _prose(path: Path) -> str:
    """A module's strings and comments (its docstrings, tables and examples; not its code)."""
    with path.open("rb") as f:
        return " ".join(t.string for t in tokenize.tokenize(f.readline) if t.type in (tokenize.STRING, tokenize.COMMENT))


def test_stage_code_and_its_docs_name_no_reserved_phrasing():
    every = [t for group in (*I.GOAL_TEMPLATES.values(), *I.STEP_TEMPLATES.values()) for t in group]
    reserved_only = (_template_words([t for t in every if t in I.RESERVED_TEMPLATES])
                     - _template_words([t for t in every if t not in I.RESERVED_TEMPLATES]))
    grammar = {"by", "for", "into", "down", "them"}  # English every text needs
    assert reserved_only - grammar  # the reserved templates have words of their own
    docs = Path(__file__).parents[3] / "docs" / "planning.md"
    section = docs.read_text().split("* `wordnet`")[1].split("## ")[0]
    for name, text in [*((n, _prose(PLANNING / n)) for n in STAGE_MODULES), ("docs/planning.md", section)]:
        words = " " + " ".join(re.findall(r"[a-z]+", text.lower())) + " "
        named = sorted(p for p in RESERVED_PHRASES if f" {p} " in words)
        named += sorted(w for w in reserved_only - grammar if f" {w} " in words)
        assert not named, (name, named)


def test_stage_code_never_reads_the_environments_secrets():
    for name in STAGE_MODULES:
        source = (PLANNING / name).read_text()
        tree = ast.parse(source)
        imported = {node.module or "" for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
        imported |= {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
        assert not any("sapien_env" in module or "splits" in module for module in imported), (name, imported)
        for secret in ("RESERVED", "reserved_phrases", "RESERVED_TEMPLATES", ".jsonl", "splits", "sapien_env"):
            assert secret not in source, (name, secret)


def test_a_world_it_was_not_written_for(tmp_path):
    import importlib.util

    path = Path(__file__).parents[3] / "tests" / "toy" / "box_world.py"
    module_spec = importlib.util.spec_from_file_location("box_world_for_wordnet", path)
    box_world = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(box_world)
    spec = load_plugins().stages.get("task_decomposer", "wordnet")
    stage = spec.build(spec.params(), BuildContext(seed=0, environment_vocabulary=box_world.VOCABULARY))
    # "carton" is a kind of box, and "box" is this world's phrase for Crate
    assert keys(stage, "Put the carton on the bench.") == [("pickup", "Crate", None), ("put", "Crate", "Bench")]
