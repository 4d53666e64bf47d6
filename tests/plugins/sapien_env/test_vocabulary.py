"""The vocabulary and instruction templates: sizes, consistency, import weight."""

from __future__ import annotations

import random
import subprocess
import sys

from step_plugins.sapien_env import instructions, layout, params, shapes, tasks, vocabulary


def test_vocabulary_is_large_enough_and_uses_alfred_structure_names():
    assert len(vocabulary.OBJECTS) >= 30
    assert len(vocabulary.RECEPTACLES) >= 15
    assert len(vocabulary.CATEGORIES) >= 40
    assert vocabulary.STRUCTURE == ("Floor", "Carpet", "Wall")
    assert vocabulary.TRAVERSABLE == {"Floor", "Carpet"}
    assert len(set(vocabulary.CATEGORIES)) == len(vocabulary.CATEGORIES)


def test_every_category_has_a_shape():
    built_by_counters = {"CounterTop", "Cabinet", "Drawer", "Sink"}
    assert set(vocabulary.OBJECTS) <= set(shapes.OBJECT_SHAPES)
    assert set(vocabulary.RECEPTACLES) - built_by_counters <= set(shapes.FURNITURE_SHAPES)
    assert set(vocabulary.FIXTURES) <= set(shapes.FURNITURE_SHAPES)
    rng = random.Random(0)
    for name, make in shapes.OBJECT_SHAPES.items():
        model = make(rng)
        assert model.parts and all(e > 0 for e in model.extent), name


def test_task_types_agree_between_modules():
    assert instructions.TASK_TYPES == tasks.TASK_TYPES
    assert set(params.SapienEnvParams().task_types) == set(tasks.TASK_TYPES)


def test_phrases_are_unique_and_map_back():
    for category, phrases in instructions.SYNONYMS.items():
        for phrase in phrases:
            assert instructions.PHRASES[phrase] == category


def test_every_template_renders_with_variety():
    rng = random.Random(3)
    slots = {"obj": "Apple", "recep": "Fridge", "mrecep": "Bowl", "lamp": "DeskLamp", "sliced": False}
    for task_type, templates in instructions.GOAL_TEMPLATES.items():
        assert len(templates) >= 4, task_type
        seen = {instructions.goal_instruction(task_type, slots, rng)[0] for _ in range(60)}
        assert len(seen) >= 4, task_type
        assert all("{" not in s for s in seen)
    for action in instructions.STEP_TEMPLATES:
        assert "{" not in instructions.step_instruction(action, "Apple", "CounterTop", rng)


def test_light_modules_import_without_sapien():
    code = (
        "import sys; import step_plugins.sapien_env.vocabulary, step_plugins.sapien_env.instructions, "
        "step_plugins.sapien_env.plugin, step_plugins.sapien_env.params; "
        "assert 'sapien' not in sys.modules and 'cv2' not in sys.modules and 'torch' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_layout_uses_only_vocabulary_categories():
    lay = layout.generate(5, 4)
    assert {i.category for i in lay.instances.values()} <= set(vocabulary.CATEGORIES)
