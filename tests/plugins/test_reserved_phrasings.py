"""No module outside the environment's instruction generator names a reserved phrasing.

The unseen splits test wording that no stage has seen: the synonyms of ``RESERVED_PHRASES`` and
the words that only the reserved instruction templates use. They are the environment's secret:
only ``plugins/sapien_env/phrases.py`` and ``instructions.py`` spell them out. Both lists are
computed here from the generator's tables, never written down. The scan walks every ``.py``
file of the repository but those two and fails, naming file and line, for

* a reserved phrase, as whole words in any case, in a string (docstrings too) or a comment;
* a reserved-only template word in a word table: a string of one or two lower-case words
  that is an item of a tuple, list, set or dict literal (a parser's keywords, a verb list).
  English closed-class words (prepositions, pronouns, particles: ``FUNCTION_WORDS``) name no
  phrasing and are left out of this list.

Identifiers are not scanned: a method named after a category's synonym is not a phrasing.
And no stage package (``plugins/`` but the environment, the core) imports the generator's two
modules: a stage reads wording from the public vocabulary its factory is given.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from collections.abc import Iterator
from pathlib import Path

from step_plugins.sapien_env import instructions, phrases

ROOT = Path(__file__).parents[2]
#: The environment's instruction generator: the only modules that may name the reserved phrasings.
ALLOWED = {Path(phrases.__file__).resolve(), Path(instructions.__file__).resolve()}
SKIPPED_DIRS = {".venv", ".git", "build", "runs", "__pycache__", ".pytest_cache"}
#: Closed-class English words: a parser cannot help knowing them, so they are no secret.
FUNCTION_WORDS = frozenset(
    "a an the this that these those it its they them their we us our you your he she him her his i me my "
    "and or but nor so yet if then than while when where as because though "
    "of to in on at by for from with without into onto upon over under above below up down off out about "
    "around through across along behind beside between near after before until via per "
    "is are was were be been am do does did has have had not no all any each every some".split()
)
_SLOT = re.compile(r"\{[^}]*\}")
_WORDS = re.compile(r"[a-z]+")
_TABLE_ENTRY = re.compile(r"^[a-z]+(?: [a-z]+)?$")


def _template_words(templates: list[str]) -> set[str]:
    return {w for t in templates for w in _WORDS.findall(_SLOT.sub(" ", t.lower()))}


def reserved_only_words() -> frozenset[str]:
    """Words of the reserved templates that no other template uses (closed-class words aside)."""
    every = [t for table in (instructions.GOAL_TEMPLATES, instructions.STEP_TEMPLATES) for ts in table.values() for t in ts]
    reserved = _template_words([t for t in every if t in instructions.RESERVED_TEMPLATES])
    seen = _template_words([t for t in every if t not in instructions.RESERVED_TEMPLATES])
    return frozenset(reserved - seen - FUNCTION_WORDS)


def _whole(terms: set[str] | frozenset[str]) -> re.Pattern[str]:
    ordered = sorted(terms, key=len, reverse=True)
    return re.compile(r"(?<![a-z])(" + "|".join(re.escape(t) for t in ordered) + r")(?![a-z])")


def _texts(source: str) -> Iterator[tuple[int, str]]:
    """(line, text) of every string constant and comment of a module."""
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            for offset, line in enumerate(node.value.splitlines() or [""]):
                yield node.lineno + offset, line
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type == tokenize.COMMENT:
            yield token.start[0], token.string


def _table_entries(source: str) -> Iterator[tuple[int, str]]:
    """(line, entry) of every short lower-case string that is an item of a collection literal."""
    for node in ast.walk(ast.parse(source)):
        items: list[ast.expr | None] = []
        if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
            items = list(node.elts)
        elif isinstance(node, ast.Dict):
            items = [*node.keys, *node.values]
        for item in items:
            if isinstance(item, ast.Constant) and isinstance(item.value, str) and _TABLE_ENTRY.match(item.value):
                yield item.lineno, item.value


def scan(path: Path, phrase_pattern: re.Pattern[str], words: frozenset[str]) -> list[str]:
    """``file:line: what`` for every reserved phrase and reserved-only word ``path`` names."""
    source = path.read_text(encoding="utf-8")
    where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
    found = {f"{where}:{line}: reserved phrase {m.group(1)!r}"
             for line, text in _texts(source) for m in phrase_pattern.finditer(text.lower())}
    found |= {f"{where}:{line}: reserved-only template word {word!r} in {entry!r}"
              for line, entry in _table_entries(source) for word in set(entry.split()) & words}
    return sorted(found)


def _modules() -> list[Path]:
    return sorted(p for p in ROOT.rglob("*.py")
                  if not SKIPPED_DIRS & set(p.relative_to(ROOT).parts) and p.resolve() not in ALLOWED)


def test_no_module_outside_the_generator_names_a_reserved_phrasing():
    pattern, words = _whole(phrases.RESERVED_PHRASES), reserved_only_words()
    modules = _modules()
    assert len(modules) > 100 and Path(__file__) in modules  # it scans the repository, itself included
    found = [hit for path in modules for hit in scan(path, pattern, words)]
    assert not found, "reserved phrasings named outside the instruction generator:\n" + "\n".join(found)


def _imports(source: str) -> Iterator[tuple[int, str]]:
    """(line, dotted name) of every module a source imports, ``from x import y`` as ``x.y`` too."""
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            yield from ((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.lineno, node.module
            yield from ((node.lineno, f"{node.module}.{alias.name}") for alias in node.names)


def test_no_stage_outside_the_environment_imports_its_instruction_generator():
    """Stages read the wording through the public vocabulary, never from the generator's tables."""
    generator = {f"step_plugins.sapien_env.{Path(path).stem}" for path in ALLOWED}
    stages = [p for p in [*(ROOT / "plugins").rglob("*.py"), *(ROOT / "step_framework").rglob("*.py")]
              if (ROOT / "plugins" / "sapien_env") not in p.parents]
    found = [f"{p.relative_to(ROOT)}:{line}: imports {name}" for p in stages
             for line, name in _imports(p.read_text(encoding="utf-8")) if name in generator]
    assert not found, "\n".join(found)
    assert ("step_plugins.sapien_env.phrases" in generator
            and any(name in generator for _, name in _imports("from step_plugins.sapien_env import phrases\n")))


def test_the_secret_is_not_empty():
    """The lists the scan looks for are the generator's: phrases and words only unseen splits use."""
    words = reserved_only_words()
    assert len(phrases.RESERVED_PHRASES) >= 20 and len(words) >= 5
    seen = [t for table in (instructions.GOAL_TEMPLATES, instructions.STEP_TEMPLATES) for ts in table.values()
            for t in ts if t not in instructions.RESERVED_TEMPLATES]
    assert not words & _template_words(seen)


def test_the_scan_finds_a_phrase_a_word_and_its_line(tmp_path):
    phrase = sorted(phrases.RESERVED_PHRASES)[0]
    word = sorted(reserved_only_words())[0]
    bad = tmp_path / "bad.py"
    bad.write_text(f'WORDS = ("put", "{word}")\n\n# a comment on {phrase.upper()}\nX = "fine"\n')
    found = scan(bad, _whole(phrases.RESERVED_PHRASES), reserved_only_words())
    assert [hit.split(": ", 1)[0] for hit in found] == [f"{bad}:1", f"{bad}:3"], found
    prose = tmp_path / "prose.py"
    prose.write_text(f'MESSAGE = "the {word} step of a longer message, for people"\nname = "{word}_count"\n')
    assert scan(prose, _whole(phrases.RESERVED_PHRASES), reserved_only_words()) == []  # not a word table
