"""WordNet relations from unknown words to the known phrases and keywords a caller gives."""

from __future__ import annotations

import pytest
from step_plugins.planning import wordnet_data

pytest.importorskip("nltk")
if not (wordnet_data.DEBIAN_WORDNET / "index.sense").is_file():
    pytest.skip("WordNet data missing: apt-get install wordnet-base wordnet-sense-index", allow_module_level=True)

from step_plugins.planning.wordnet_words import WordNetWords

PHRASES = {"fridge": "Fridge", "sofa": "Sofa", "pan": "Pan", "frying pan": "Pan", "watch": "Watch",
           "pillow": "Pillow", "statue": "Statue", "cabinet": "Cabinet", "bed": "Bed", "book": "Book",
           "plate": "Plate", "bowl": "Bowl"}
KEYWORDS = ("put", "place", "chill", "cook", "examine", "take", "slice", "close")


@pytest.fixture(scope="module")
def words(tmp_path_factory):
    return WordNetWords(wordnet_data.load(tmp_path_factory.mktemp("nltk")), PHRASES, KEYWORDS)


@pytest.mark.parametrize(("word", "category"), [
    ("icebox", "Fridge"),  # a synonym
    ("lounge", "Sofa"),
    ("divan", "Sofa"),
    ("frypan", "Pan"),
    ("ticker", "Watch"),
    ("volume", "Book"),
    ("bureau", None),  # no phrase of this table is a dresser
    ("happiness", None),  # no thing at all
])
def test_category(words, word, category):
    assert words.category(word) == category


@pytest.mark.parametrize(("word", "keyword"), [
    ("lay", "put"), ("refrigerate", "chill"), ("microwave", "cook"), ("scrutinize", "examine"), ("study", "examine"),
    ("seize", "take"), ("put", "put"), ("close", "close"),
    ("sing", None),
])
def test_keyword(words, word, keyword):
    assert words.keyword(word) == keyword


def test_modifier_similarity_and_materials(words):
    assert words.similarity("end", "side") > words.similarity("end", "dining")
    assert words.similarity("end", "side") == words.similarity("side", "end")
    assert words.is_material("plastic") and not words.is_material("end")
    assert ("trash", "can") in words.compounds("dustbin")
