"""Every category a planner, decomposer or prompt table names exists in the environment's vocabulary.

Household facts live in the environment (``Environment.vocabulary()``); a plugin that spells a
category itself (a prompt example, a phrase table, a tokenizer corpus) must spell one the
environment has. The scan reads every string constant of those modules: a constant that is a
single CamelCase name, and every multi-word CamelCase token inside longer text, must be a
category, an action name, or one of the protocol words listed here.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

from step_framework.types import BASE_ACTION_NAMES, INTERACTION_NAMES
from step_plugins.sapien_env.vocabulary import VOCABULARY

PLUGINS = Path(__file__).parents[2] / "plugins"
#: The synthetic test worlds of perception have vocabularies of their own.
OWN_WORLDS = {"synthetic.py", "sapien_room.py"}
SCANNED = sorted(
    path
    for path in [*(PLUGINS / "planning").rglob("*.py"), *(PLUGINS / "vlm").glob("*.py"),
                 *(PLUGINS / "perception").glob("*.py")]
    if path.name not in OWN_WORLDS
)
#: Capitalised words in those modules that are not categories (prompt headings, model names...).
NOT_CATEGORIES = {
    "Stop", "Marker", "Decision", "Reasoning", "Thought", "Instruction", "Subgoal", "Holding", "Action",
    "Answer", "Feedback", "History", "Markers", "Map", "View", "Steps", "Known", "Category", "None",
    "GroundingDINO", "GroundingDino", "SemanticMap", "PlannerInput", "RenderedMap", "CamelCase", "TVStand",
    "BaseAction", "StageBase", "MarkerSet", "BuildContext", "GenerationParams", "QwenVL", "OpenAI",
    "Qwen", "ObjectNav", "SemExp", "Accept", "Authorization", "WordNet",
}
_SINGLE = re.compile(r"^[A-Z][a-z]+(?:[A-Z][a-z]*)*$")
_MULTI = re.compile(r"\b[A-Z][a-z]+(?:[A-Z][a-z]+)+\b")


def _names(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docstrings = {id(node.value) for node in ast.walk(tree) if isinstance(node, ast.Expr)}
    exports = [node.value for node in ast.walk(tree) if isinstance(node, ast.Assign)
               and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets)]
    docstrings |= {id(item) for value in exports for item in ast.walk(value)}
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
            text = node.value
            if _SINGLE.match(text) and len(text) > 2:
                names.add(text)
            names |= set(_MULTI.findall(text))
    return names


def test_names_in_plugin_tables_and_prompts_are_categories():
    actions = BASE_ACTION_NAMES | INTERACTION_NAMES
    known = set(VOCABULARY.categories) | actions | {a + "s" for a in actions} | NOT_CATEGORIES
    unknown = {f"{path.relative_to(PLUGINS)}: {name}" for path in SCANNED for name in _names(path) - known}
    assert not unknown, "names the environment's vocabulary does not have:\n" + "\n".join(sorted(unknown))


def test_phrase_table_targets_are_categories():
    assert set(VOCABULARY.phrases.values()) <= set(VOCABULARY.categories)


def test_the_scan_finds_a_misspelt_category(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text('CLEAN = ["SinkBasin", "Faucet"]\nPROMPT = "put it in the SinkBasin first"\n')
    assert "SinkBasin" in _names(bad) - set(VOCABULARY.categories)
