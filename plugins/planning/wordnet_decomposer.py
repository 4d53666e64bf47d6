"""The `wordnet` task decomposer: the rules parser, after unknown words are put into known ones.

An instruction is read left to right and rewritten in the words the parser knows
(:class:`Canonicaliser`), then parsed and expanded as the `rules` decomposer does:

- a known phrase of the vocabulary stays, longest first;
- an unknown compound WordNet knows ("easy chair") names the category it maps to;
- "A of B" reads as "B A" when that is a known phrase (a bottle of X -> X bottle);
- "M H" reads as a known "M' H" when M and M' name the same category, as the one category
  whose phrases use the word M ("salt grinder" -> salt shaker), or as the known "X H" whose X
  is most like M in WordNet;
- an unknown word maps through WordNet (:class:`~.wordnet_words.WordNetWords`): a verb where a
  clause starts, or a past participle after an article, to a known keyword ("lay" -> put,
  "iced" -> freeze, "nuke" -> cook; a leading category noun that is also a verb is read as the
  verb), any other word to a category ("lounge" -> sofa); a word ending in a known phrase
  names it ("teaspoon" -> spoon);
- of two categories named back to back, the second is the head noun ("bread knife" -> knife).

What is known is the vocabulary's phrases and the parser's own word lists, nothing else: the
stage never reads an environment's split files or its lists of reserved phrasings.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from step_framework.errors import UserError
from step_framework.stages import BuildContext, StageBase
from step_framework.types import Episode, Subgoal

from . import language
from .language import Lexicon, TaskParse, normalize, parse, parse_step, split_camel
from .params import WordNetParams
from .subgoals import expand
from .wordnet_words import MODIFIER_SIMILARITY, WordNetWords

log = logging.getLogger(__name__)

#: English function words: never looked up (they name no object and no action).
FUNCTION_WORDS = frozenset((
    "a", "an", "the", "it", "its", "them", "this", "that", "these", "those", "some", "any", "one", "in", "on",
    "into", "onto", "to", "of", "for", "by", "with", "from", "at", "near", "under", "over", "up", "down", "off",
    "out", "and", "or", "then", "while", "after", "before", "so", "please", "could", "would", "you", "can",
    "will", "me", "us", "i", "is", "are", "be", "there", "here", "when", "where", "all",
))
#: Words after which a clause's verb comes.
CLAUSE_STARTS = frozenset({"and", "then", "while", "please", "to", "you"})
#: Articles, after which a past participle describes the object ("an iced mug").
ARTICLES = frozenset({"a", "an", "the"})
#: Longest phrase, in words, looked up.
MAX_WORDS = 4
#: Shortest known phrase a word may end in ("teaspoon" -> spoon) and shortest rest before it.
MIN_SUFFIX, MIN_PREFIX = 3, 3


def keyword_phrases() -> tuple[str, ...]:
    """The instruction words the rules parser branches on (its word lists and step verbs)."""
    lists = (language.HEAT_WORDS, language.COOL_WORDS, language.CLEAN_WORDS, language.LOOK_WORDS,
             language.TWO_WORDS, language.SLICE_WORDS, language.PUT_WORDS, language.WITH_WORDS,
             *(verbs for _, verbs in language.STEP_VERBS))
    return tuple(dict.fromkeys(word for words in lists for word in words))


def _singulars(token: str) -> list[str]:
    """``token`` and the singulars English endings allow ("boxes": boxes, box, boxe); WordNet lists
    some plurals as words of their own, with senses their singular lacks."""
    forms = [token]
    if token.endswith("es") and len(token) > 4:
        forms.append(token[:-2])
    if token.endswith("s") and len(token) > 3:
        forms.append(token[:-1])
    return forms


@dataclass(frozen=True)
class Reading:
    """What the decomposer made of one instruction.

    Attributes:
        text: the instruction in known words (what the parser read).
        task: the task it describes, None when there is none.
        reason: why there is no task (None when there is one).
    """

    text: str
    task: TaskParse | None
    reason: str | None = None


class Canonicaliser:
    """Rewrites an instruction into phrases the lexicon knows and keywords the parser knows."""

    def __init__(self, lexicon: Lexicon, words: WordNetWords) -> None:
        self.lexicon = lexicon
        self.words = words
        keywords = keyword_phrases()
        self.known_tokens = FUNCTION_WORDS | {t for k in keywords for t in k.split()}
        heads: dict[str, list[tuple[str, str]]] = {}  # last word -> (modifier, category) of 2-word phrases
        modifier_of: dict[str, set[str]] = {}  # a phrase's non-final word -> the categories using it
        for phrase, category in lexicon.table.items():
            tokens = phrase.split()
            if len(tokens) == 2:
                heads.setdefault(tokens[1], []).append((tokens[0], category))
            for token in tokens[:-1]:
                modifier_of.setdefault(token, set()).add(category)
        self._heads = heads
        self._modifier_of = {t: next(iter(c)) for t, c in modifier_of.items()
                             if len(c) == 1 and t not in self.known_tokens}

    def rewrite(self, instruction: str) -> str:
        """``instruction`` in known words (normalised: lower case, single spaces)."""
        tokens = normalize(instruction).split()
        out: list[tuple[str, str | None]] = []  # (text, category it names or None)
        i = 0
        while i < len(tokens):
            step, item = self._at(tokens, i)
            if item[1] is not None and out and out[-1][1] is not None:
                out.pop()  # two categories back to back: the second is the head noun
            out.append(item)
            i += step
        return " ".join(text for text, _ in out)

    def _at(self, tokens: list[str], i: int) -> tuple[int, tuple[str, str | None]]:
        """How many tokens from ``i`` make one item, and the item."""
        table = self.lexicon.table
        for size in range(min(MAX_WORDS, len(tokens) - i), 1, -1):
            span = tokens[i : i + size]
            phrase = " ".join(span)
            if phrase in table:
                return size, self._named(table[phrase])
            category = self._compound(span)
            if category is not None:
                return size, self._named(category)
        token = tokens[i]
        previous = tokens[i - 1] if i else None
        after_article = previous in ARTICLES
        if previous is None or previous in CLAUSE_STARTS or after_article:
            keyword = self._verb(token, leading=previous in (None, "please"), participle=after_article)
            if keyword is not None:
                return 1, (keyword, None)
        if token in table:
            return 1, self._named(table[token])
        if token not in self.known_tokens and not token.isdigit():
            for form in _singulars(token):
                category = (self.words.category(form) or self._suffix(form) or self._named_compound(form)
                            or self.words.sibling(form))
                if category is not None:
                    return 1, self._named(category)
        return 1, (token, None)

    def _verb(self, token: str, leading: bool, participle: bool) -> str | None:
        """The keyword an unknown verb means; a leading known noun may be a verb too ("nuke" is
        cook; so is a leading appliance that is also a verb). After an article only a past
        participle counts ("an iced mug"): a noun there is never read as a verb."""
        if token in self.known_tokens or token.isdigit():
            return None
        if token in self.lexicon.table and not leading:
            return None
        if participle and (token.endswith("ing") or self.words.wordnet.morphy(token, "v") in (None, token)):
            return None  # "a serving bowl" names a bowl; "an iced mug" says what to do with it
        return self.words.keyword(token)

    def _compound(self, span: list[str]) -> str | None:
        if any(t in self.known_tokens for t in span if t != "of"):
            return None
        if span[0] == "of" or span[-1] == "of":
            return None
        table = self.lexicon.table
        if len(span) == 3 and span[1] == "of":  # a bottle of X -> X bottle
            for head in (span[2], self.words.wordnet.morphy(span[2], "n")):
                if head and f"{head} {span[0]}" in table:
                    return table[f"{head} {span[0]}"]
        category = self.words.category("_".join(span))
        if category is not None:
            return category
        if len(span) == 2:
            modifier, head = span
            for other, category in self._heads.get(head, ()):
                if modifier in table and table.get(other) == table[modifier]:  # M, M' one category
                    return category
            if head not in table and modifier not in table and modifier in self._modifier_of:  # "salt grinder"
                return self._modifier_of[modifier]
            return self._similar_modifier(modifier, head)
        return None

    def _similar_modifier(self, modifier: str, head: str) -> str | None:
        """The category of the known "X H" whose X is most like the modifier; when H is unknown, of
        the known "X Y" with X like the modifier and Y like the head. None unless like enough
        (:data:`MODIFIER_SIMILARITY`) and one category is best."""
        return self._best(self._scored(modifier, head))

    def _scored(self, modifier: str, head: str) -> list[tuple[float, str]]:
        if modifier in self.known_tokens or modifier in self.lexicon.table:
            return []
        similarity = self.words.similarity
        if head in self.lexicon.table:  # a plastic box is a box: what it is made of is no kind
            if self.words.is_material(modifier):
                return []
            return [(similarity(modifier, other), category) for other, category in self._heads.get(head, ())]
        return [(min(similarity(modifier, other), similarity(head, last)), category)
                for last, pairs in self._heads.items() for other, category in pairs]

    @staticmethod
    def _best(scored: list[tuple[float, str]]) -> str | None:
        scored = sorted(scored, reverse=True)
        if not scored or scored[0][0] < MODIFIER_SIMILARITY:
            return None
        if any(score == scored[0][0] and category != scored[0][1] for score, category in scored[1:]):
            return None
        return scored[0][1]

    def _named_compound(self, token: str) -> str | None:
        """A one-word name read through the two-word names WordNet also has for it."""
        return self._best([pair for modifier, head in self.words.compounds(token)
                           for pair in self._scored(modifier, head)])

    def _suffix(self, token: str) -> str | None:
        """The known phrase a one-word name ends in ("teaspoon" -> spoon)."""
        table = self.lexicon.table
        for start in range(MIN_PREFIX, len(token) - MIN_SUFFIX + 1):
            if token[start:] in table:
                return table[token[start:]]
        return None

    @staticmethod
    def _named(category: str) -> tuple[str, str | None]:
        return split_camel(category), category


class WordNetDecomposer(StageBase):
    """The rules parser over instructions rewritten into known words through WordNet."""

    def __init__(self, params: WordNetParams, lexicon: Lexicon, canonicaliser: Canonicaliser) -> None:
        self.params = params
        self.lexicon = lexicon
        self.canonicaliser = canonicaliser

    def read(self, instruction: str) -> Reading:
        """The instruction in known words and the task it describes (or why there is none)."""
        text = self.canonicaliser.rewrite(instruction)
        if not text:
            return Reading(text, None, "the instruction is empty")
        task = parse(text, self.lexicon)
        if task is None:
            return Reading(text, None, "it names no category of the vocabulary, not even through WordNet")
        return Reading(text, task)

    def decompose(self, episode: Episode) -> list[Subgoal]:
        steps = episode.step_instructions if self.params.use_step_instructions else ()
        if steps:
            subgoals = self._from_steps(list(steps))
            if subgoals:
                return subgoals
        reading = self.read(episode.instruction)
        if reading.task is None:
            log.info("wordnet decomposer: no subgoals for %r: %s", episode.instruction, reading.reason)
            return []
        return expand(reading.task, self.lexicon.vocabulary)

    def _from_steps(self, sentences: list[str]) -> list[Subgoal]:
        """One primitive per step sentence, each rewritten first; empty if any fails to parse."""
        out: list[Subgoal] = []
        for sentence in sentences:
            subgoal = parse_step(self.canonicaliser.rewrite(sentence), self.lexicon)
            if subgoal is None:
                return []
            out.append(Subgoal(subgoal.action, subgoal.target, subgoal.receptacle, sentence.strip()))
        return out


def build_wordnet(params: WordNetParams, context: BuildContext) -> WordNetDecomposer:
    """Factory registered as task_decomposer ``wordnet``; uses the environment's vocabulary and WordNet."""
    from .wordnet_data import load

    vocabulary = context.vocabulary()
    if vocabulary is None:
        raise UserError("task_decomposer 'wordnet' needs an environment to read its vocabulary from",
                        hint="name an environment in the recipe")
    lexicon = Lexicon(vocabulary)
    wordnet = load(Path(params.data_dir).expanduser() if params.data_dir else None)
    keywords = [k for k in keyword_phrases() if " " not in k]
    return WordNetDecomposer(params, lexicon, Canonicaliser(lexicon, WordNetWords(wordnet, lexicon.table, keywords)))
