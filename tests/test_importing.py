"""One home for importing what a string names: modules, .py files and "module:attribute"."""

from __future__ import annotations

from pathlib import Path

import pytest

from step_framework.importing import import_attribute, import_module_or_file

TOY = Path(__file__).parent / "toy" / "kind_plugin.py"


def test_a_file_is_imported_once_and_a_dotted_name_as_usual():
    first = import_module_or_file(str(TOY))
    assert import_module_or_file(str(TOY)) is first and hasattr(first, "step_register_kinds")
    assert import_module_or_file("step_framework.kinds").__name__ == "step_framework.kinds"


def test_module_attribute():
    from step_framework.kinds import KindRegistry

    assert import_attribute("step_framework.kinds:KindRegistry") is KindRegistry
    with pytest.raises(AttributeError):
        import_attribute("step_framework.kinds:NoSuchThing")
    with pytest.raises(ImportError, match="not of the form 'module:attribute'"):
        import_attribute("step_framework.kinds.KindRegistry")
