"""A deliberately broken teacher: the template's text, but its decision names another marker
(used to show that consistency checking rejects every such sample)."""

from __future__ import annotations

import re

from step_framework import hookimpl
from step_framework.registry import NoParams
from step_plugins.data.components import TeacherText
from step_plugins.data.teachers import TemplateTeacher


class WrongMarkerTeacher(TemplateTeacher):
    """Writes the template's reasoning, then points at a marker the label does not name."""

    def write(self, keyframe, label, prompt) -> TeacherText:
        text = super().write(keyframe, label, prompt).text
        others = sorted(set(keyframe.planner_input.markers) - {label.marker_id})
        wrong = others[0] if others else 999
        return TeacherText(re.sub(r"Decision: .*$", f"Decision: Marker {wrong}", text))


def build(params, context) -> WrongMarkerTeacher:
    """Factory of the ``wrong_marker`` teacher."""
    return WrongMarkerTeacher()


@hookimpl
def step_register_stages(registry) -> None:
    registry.add("teacher", "wrong_marker", build, params=NoParams, summary="names the wrong marker (tests only)")
