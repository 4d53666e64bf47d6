"""Reserved phrasings: which they are, and that the seen draws never use them."""

from __future__ import annotations

import random

from step_plugins.sapien_env import instructions as I
from step_plugins.sapien_env.phrases import PHRASES, RESERVED_PHRASES, SYNONYMS, synonyms
from step_plugins.sapien_env.vocabulary import VOCABULARY


def test_reserved_phrasings_follow_the_rule_and_leave_a_seen_choice():
    for table in (I.GOAL_TEMPLATES, I.STEP_TEMPLATES):
        for options in table.values():
            reserved = [t for t in options if t in I.RESERVED_TEMPLATES]
            assert reserved == ([options[-1]] if len(options) >= 2 else [])
    kept = set(PHRASES) - RESERVED_PHRASES
    for category, options in SYNONYMS.items():
        reserved = [p for p in options if p in RESERVED_PHRASES]
        assert reserved in ([options[-1]], []) and (len(options) >= 2 or not reserved)
        if len(options) >= 2 and not reserved:  # only where the phrase's words live on in a kept phrase
            assert any(f" {options[-1]} " in f" {k} " for k in kept if k != options[-1]), options[-1]
        assert synonyms(category, False)[0] == options[0]  # the canonical phrase is never reserved
    for phrase in RESERVED_PHRASES:  # a reserved phrase reaches no seen split inside a longer one
        assert not [k for k in kept if f" {phrase} " in f" {k} "], phrase
    assert RESERVED_PHRASES <= set(PHRASES) <= set(VOCABULARY.phrases)
    # the environment holds them out: stages that are not privileged get the public record without them
    assert VOCABULARY.held_out == RESERVED_PHRASES
    public = VOCABULARY.public()
    assert not public.held_out and set(public.phrases) == set(VOCABULARY.phrases) - RESERVED_PHRASES
    assert not RESERVED_PHRASES & (set(public.plurals) | set(public.plurals.values()))


def test_seen_draws_never_use_reserved_phrasings_and_all_draws_are_unchanged():
    slots = {"obj": "Apple", "recep": "Fridge", "mrecep": "Bowl", "lamp": "DeskLamp", "sliced": True}
    for task_type in I.TASK_TYPES:
        seen = set(I.goal_sentences(task_type, slots, allow_reserved=False))
        every = set(I.goal_sentences(task_type, slots, allow_reserved=True))
        rng = random.Random(task_type)
        drawn = {I.goal_instruction(task_type, slots, rng, allow_reserved=False) for _ in range(300)}
        assert drawn <= seen and len(drawn) > len(seen) // 2
        assert {I.goal_instruction(task_type, slots, rng) for _ in range(300)} <= every
    for action in I.STEP_TEMPLATES:
        rng = random.Random(action)
        drawn = {I.step_instruction(action, "Apple", "Fridge", rng, allow_reserved=False) for _ in range(100)}
        assert drawn == I.step_sentences(action, "Apple", "Fridge", allow_reserved=False)
    # allow_reserved (the default) draws exactly what the full tables gave before reservation
    rng, old = random.Random(7), random.Random(7)
    for _ in range(50):
        options = I.STEP_TEMPLATES["navigate"]
        expected = old.choice(options).format(target=old.choice(SYNONYMS["Sofa"]), receptacle="", prep="")
        assert I.step_instruction("navigate", "Sofa", None, rng) == expected
