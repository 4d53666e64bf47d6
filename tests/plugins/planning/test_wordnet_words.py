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
    ("refrigerator", "Fridge"),  # a synonym
    ("couch", "Sofa"),
    ("skillet", "Pan"),
    ("wristwatch", "Watch"),  # a kind of watch
    ("novel", "Book"),
    ("cushion", "Pillow"),  # the one category that is a kind of cushion (not the hovercraft's air layer)
    ("sculpture", "Statue"),
    ("cupboard", "Cabinet"),
    # a bowl is a kind of dish, a plate is defined as one; WordNet's texts use the plate sense more
    ("dish", "Plate"),  # its definition: "a small room (or recess) or cabinet used for storage space"
    ("chest_of_drawers", None),  # no phrase of this table is a dresser
    ("happiness", None),  # no thing at all
])
def test_category(words, word, category):
    assert words.category(word) == category


@pytest.mark.parametrize(("word", "keyword"), [
    ("set", "put"), ("chilled", "chill"), ("microwave", "cook"), ("inspect", "examine"), ("put", "put"),
    ("shut", "close"), ("cut", "slice"),  # a more particular verb: to slice is to cut
    ("sing", None),
])
def test_keyword(words, word, keyword):
    assert words.keyword(word) == keyword


def test_modifier_similarity_and_materials(words):
    assert words.similarity("end", "side") > words.similarity("end", "dining")
    assert words.similarity("end", "side") == words.similarity("side", "end")
    assert words.is_material("cardboard") and not words.is_material("end")
    assert ("waste", "basket") in words.compounds("wastebasket")
