"""Words the vocabulary does not list, mapped through WordNet onto what it does.

:class:`WordNetWords` answers two questions, each cached:

- :meth:`~WordNetWords.category`: which category an unknown noun (or compound, with ``_``)
  names: a synonym in the same synset ("lounge" -> sofa), the one category among the kinds of
  it, a more general word above it ("teacup" -> cup), or what its definition names;
- :meth:`~WordNetWords.keyword`: which known instruction word an unknown verb or participle
  means ("lay" -> put, "iced" -> freeze, "nuke" -> cook).

Known phrases and keywords are given by the caller (the vocabulary's phrases, the parser's
word lists): nothing here names a household fact of its own.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from functools import lru_cache
from typing import Any

#: Noun senses of a word that are tried (WordNet orders them most frequent first).
NOUN_SENSES = 3
#: Verb senses of a word that are tried.
VERB_SENSES = 3
#: WordNet's lexicographer files of things one can see and handle: other senses (a feeling, a
#: time, a person, a layer of air) are skipped.
THING_FILES = frozenset({"noun.artifact", "noun.food", "noun.plant", "noun.object"})
#: Wu-Palmer similarity two modifiers (or heads) need to count as alike (two unrelated artifacts
#: score about 0.7, two kinds of container nearly 0.9).
MODIFIER_SIMILARITY = 0.75
#: Shortest word of a definition that counts when two definitions are compared ("drinking", not "open").
TELLING_LENGTH = 5
#: Steps up the hypernym tree, and down the hyponym tree, that still count.
HYPERNYM_DEPTH = 2
HYPONYM_DEPTH = 2


def _commonest(kinds: dict[str, int]) -> str | None:
    """The one kind, or the kind WordNet's tagged texts use most when several are (None on a tie)."""
    if len(kinds) == 1:
        return next(iter(kinds))
    ranked = sorted(kinds.values(), reverse=True)
    if len(ranked) > 1 and ranked[0] > ranked[1]:
        return max(kinds, key=kinds.__getitem__)
    return None


def _telling(definition: str) -> set[str]:
    """A definition's words of :data:`TELLING_LENGTH` letters or more."""
    words = "".join(c if c.isalpha() else " " for c in definition.lower()).split()
    return {w for w in words if len(w) >= TELLING_LENGTH}


def _lemma_phrases(synset: Any) -> list[str]:
    return [name.replace("_", " ").lower() for name in synset.lemma_names()]


class WordNetWords:
    """Unknown words -> known categories and keywords, through one WordNet reader."""

    def __init__(self, wordnet: Any, phrases: Mapping[str, str], keywords: Collection[str]) -> None:
        """``phrases``: known phrase -> category; ``keywords``: known one-word instruction words."""
        self.wordnet = wordnet
        self.phrases = dict(phrases)
        self.keywords = frozenset(keywords)
        self.category = lru_cache(maxsize=None)(self._category)
        self.keyword = lru_cache(maxsize=None)(self._keyword)
        self.sibling = lru_cache(maxsize=None)(self._sibling)
        self._genus: dict[str, dict[str, int]] | None = None
        self._similarity = lru_cache(maxsize=None)(self._pair_similarity)

    def _known(self, synset: Any) -> list[str]:
        return [self.phrases[p] for p in _lemma_phrases(synset) if p in self.phrases]

    def senses(self, word: str) -> list[Any]:
        """The first noun senses of ``word`` that are things (see :data:`THING_FILES`)."""
        return [s for s in list(self.wordnet.synsets(word, "n"))[:NOUN_SENSES] if s.lexname() in THING_FILES]

    def _category(self, word: str) -> str | None:
        """The category ``word`` (lower case, ``_`` between the words of a compound) names, or None:
        a synonym, else the category that is a kind of it (a hyponym, or defined as one: the
        commonest when several are), else a more general word, else the one category its
        definition names (before any ';')."""
        senses = self.senses(word)
        for synset in senses:
            found = self._known(synset)
            if found:
                return found[0]
        for index, synset in enumerate(senses):
            kinds = self._below(synset)
            if index == 0:
                for category, count in self._defined_as(word).items():
                    kinds[category] = max(kinds.get(category, 0), count)
            kind = _commonest(kinds)
            if kind is not None:
                return kind
        for synset in senses:
            above = self._above(synset)
            if above:
                return above
        for synset in senses[:1]:
            named = self._defined(synset)
            if len(named) == 1:
                return next(iter(named))
        return None

    def _sibling(self, word: str) -> str | None:
        """The one category among the other kinds of what ``word`` is a kind of whose definition
        shares the most telling words with its own (two drinking vessels both say "drinking"), or
        None. A shared word counts 1/n when n of the kinds' definitions use it."""
        senses = self.senses(word)
        if not senses:
            return None
        synset = senses[0]
        scored: dict[str, float] = {}
        for hypernym in synset.hypernyms():
            genus = set(_lemma_phrases(hypernym))
            kinds = [_telling(k.definition()) - genus for k in hypernym.hyponyms() if k != synset]
            own = _telling(synset.definition()) - genus
            uses = {w: sum(w in kind for kind in kinds) for w in own}
            for sibling, telling in zip([k for k in hypernym.hyponyms() if k != synset], kinds):
                score = sum(1 / uses[w] for w in own & telling)
                for category in self._known(sibling):
                    scored[category] = max(scored.get(category, 0.0), score)
        ranked = sorted(scored.items(), key=lambda item: -item[1])
        if not ranked or ranked[0][1] == 0 or (len(ranked) > 1 and ranked[1][1] == ranked[0][1]):
            return None
        return ranked[0][0]

    def _defined(self, synset: Any) -> set[str]:
        """Categories named in the definition's first part (before any ';')."""
        tokens = "".join(c if c.isalnum() else " " for c in synset.definition().split(";")[0].lower()).split()
        return {self.phrases[" ".join(tokens[i : i + n])] for n in (3, 2, 1) for i in range(len(tokens) - n + 1)
                if " ".join(tokens[i : i + n]) in self.phrases}

    def similarity(self, first: str, second: str) -> float:
        """The highest Wu-Palmer similarity of the two words' first noun senses (0 when unknown)."""
        return self._similarity(*sorted((first, second)))

    def _pair_similarity(self, first: str, second: str) -> float:
        pairs = [(a, b) for a in list(self.wordnet.synsets(first, "n"))[:NOUN_SENSES]
                 for b in list(self.wordnet.synsets(second, "n"))[:NOUN_SENSES]]
        return max((a.wup_similarity(b) or 0.0 for a, b in pairs), default=0.0)

    def is_material(self, word: str) -> bool:
        """Whether the first noun sense of ``word`` is a substance ("plastic"): as a modifier it
        says what a thing is made of, not which kind it is."""
        first = list(self.wordnet.synsets(word, "n"))[:1]
        return bool(first) and first[0].lexname() == "noun.substance"

    def compounds(self, word: str) -> list[tuple[str, str]]:
        """(modifier, head) of the two-word names of ``word``'s senses ("dustbin": trash can, garbage can, ...)."""
        out = []
        for synset in self.senses(word):
            for name in synset.lemma_names():
                parts = name.lower().split("_")
                if len(parts) == 2 and (parts[0], parts[1]) not in out:
                    out.append((parts[0], parts[1]))
        return out

    def _above(self, synset: Any) -> str | None:
        level = [synset]
        for _ in range(HYPERNYM_DEPTH):
            level = [h for s in level for h in s.hypernyms() + s.instance_hypernyms()]
            for hypernym in level:
                found = self._known(hypernym)
                if found:
                    return found[0]
        return None

    def _counted(self, synset: Any) -> dict[str, int]:
        """The categories a synset's lemmas name, each with how often WordNet's tagged texts use it."""
        found: dict[str, int] = {}
        for lemma in synset.lemmas():
            phrase = lemma.name().replace("_", " ").lower()
            if phrase in self.phrases:
                category = self.phrases[phrase]
                found[category] = max(found.get(category, 0), lemma.count())
        return found

    def _below(self, synset: Any) -> dict[str, int]:
        """The categories among the kinds of ``synset`` (down :data:`HYPONYM_DEPTH` steps), counted."""
        found: dict[str, int] = {}
        level = [synset]
        for _ in range(HYPONYM_DEPTH):
            level = [h for s in level for h in s.hyponyms()]
            for hyponym in level:
                for category, count in self._counted(hyponym).items():
                    found[category] = max(found.get(category, 0), count)
        return found

    def _defined_as(self, word: str) -> dict[str, int]:
        """The categories whose definition begins with ``word`` ("a <word> that ..."), counted."""
        if self._genus is None:
            self._genus = {}
            for phrase in self.phrases:
                for synset in self.wordnet.synsets(phrase.replace(" ", "_"), "n"):  # every sense
                    if synset.lexname() not in THING_FILES:
                        continue
                    tokens = [t for t in synset.definition().lower().split() if t.isalpha()][:2]
                    genus = tokens[1] if tokens[:1] in (["a"], ["an"], ["the"]) and len(tokens) > 1 else tokens[0]
                    for category, count in self._counted(synset).items():
                        entry = self._genus.setdefault(genus, {})
                        entry[category] = max(entry.get(category, 0), count)
        return dict(self._genus.get(self.wordnet.morphy(word, "n") or word, {}))  # a plural: its singular

    def _keyword(self, word: str) -> str | None:
        """The known keyword the verb or participle ``word`` means, or None: sense by sense, one of
        its synonyms, a more general verb, or (for its main sense only) a more particular one."""
        lemmas = [word]
        base = self.wordnet.morphy(word, "v")
        if base and base not in lemmas:
            lemmas.insert(0, base)
        for lemma in lemmas:
            if lemma in self.keywords:
                return lemma
        for lemma in lemmas:
            for sense, synset in enumerate(list(self.wordnet.synsets(lemma, "v"))[:VERB_SENSES]):
                below = synset.hyponyms() if sense == 0 else []  # only the word's main sense
                for related in [synset, *synset.hypernyms(), *below]:
                    for phrase in _lemma_phrases(related):
                        if phrase in self.keywords:
                            return phrase
        return None
