"""One running episode: the world's rules plus its SAPIEN rendering, stepped by actions."""

from __future__ import annotations

import numpy as np

from step_framework.types import Action, BaseAction, Interaction

from .layout import Layout
from .params import SimConfig
from .scene import Frame, SceneRenderer
from .vocabulary import is_interactable
from .params import PITCH_STEP
from .world import ActionResult, AgentState, World, fail


class Simulator:
    """Steps a :class:`World`; the view is re-rendered lazily after every successful action."""

    def __init__(self, layout: Layout, start: AgentState, config: SimConfig) -> None:
        self.config = config
        self.layout = layout
        self.world = World.from_layout(
            layout, start, eye_height=config.eye_height, rotate_step=config.rotate_step_deg, reach_m=config.reach_m
        )
        self.world.min_visible_pixels = config.min_visible_pixels
        self.renderer = SceneRenderer(layout, config.width, config.height, config.hfov_deg)
        self._frame: Frame = self.renderer.render(self.world)
        self._dirty = False
        self.world.refresh = self._refresh

    @property
    def frame(self) -> Frame:
        """The current view, rendered on demand (every change marks it stale)."""
        if self._dirty:
            self._frame = self.renderer.render(self.world)
            self._dirty = False
        return self._frame

    def _refresh(self) -> None:
        self.frame  # noqa: B018 - renders if stale

    def resolve_target(self, action: Action) -> int | None:
        """The instance an interaction names: its id, else the interactable instance that covers
        most of its mask."""
        if action.object_id is not None:
            return int(action.object_id)
        if action.mask is None:
            return None
        mask = np.asarray(action.mask, dtype=bool)
        if mask.shape != self.frame.instance_ids.shape:
            return None
        ids = self.frame.instance_ids[mask]
        ids = ids[ids > 0]
        if ids.size == 0:
            return None
        values, counts = np.unique(ids, return_counts=True)
        order = np.argsort(-counts, kind="stable")
        for idx in order:
            iid = int(values[idx])
            if is_interactable(self.layout.instances[iid].category):
                return iid
        return None

    def _interact(self, action: Action) -> ActionResult:
        w = self.world
        self._refresh()
        iid = self.resolve_target(action)
        failure = w.check_target(iid, action.name)
        if failure is not None:
            return failure
        assert iid is not None
        name = action.name
        if name == Interaction.PICKUP.value:
            return w.pickup(iid)
        if name == Interaction.PUT.value:
            return w.put(iid)
        if name in (Interaction.OPEN.value, Interaction.CLOSE.value):
            return w.open_close(iid, name == Interaction.OPEN.value)
        if name in (Interaction.TOGGLE_ON.value, Interaction.TOGGLE_OFF.value):
            return w.toggle(iid, name == Interaction.TOGGLE_ON.value)
        return w.slice(iid)

    def step(self, action: Action) -> ActionResult:
        """Execute ``action``; the frame is re-rendered when anything changed."""
        w = self.world
        name = action.name
        if name == BaseAction.MOVE_AHEAD.value:
            result = w.move_ahead()
        elif name == BaseAction.ROTATE_LEFT.value:
            result = w.rotate(+1.0)
        elif name == BaseAction.ROTATE_RIGHT.value:
            result = w.rotate(-1.0)
        elif name == BaseAction.LOOK_UP.value:
            result = w.look(-PITCH_STEP)
        elif name == BaseAction.LOOK_DOWN.value:
            result = w.look(+PITCH_STEP)
        elif action.is_interaction:
            result = self._interact(action)
        elif name == "Stop":
            result = ActionResult(True)
        else:
            result = fail("unknown_action", action=name)
        if result.success and name != "Stop":
            w.apply_rules()
            self._dirty = True
        return result

    def close(self) -> None:
        self.renderer.close()
