"""Base-action decisions: turning (towards a bearing), stepping ahead, tilting the camera."""

from __future__ import annotations

from step_framework.types import BaseAction, Decision

from .context import Context


def base(action: BaseAction) -> Decision:
    """Execute one base action as is."""
    return Decision("base_action", action=action.value)


def rotate_left() -> Decision:
    """Turn left in place."""
    return base(BaseAction.ROTATE_LEFT)


def move_ahead() -> Decision:
    """Step forward."""
    return base(BaseAction.MOVE_AHEAD)


def turn_towards(bearing_deg: float, *, left_if_ahead: bool = False) -> Decision:
    """RotateLeft for a bearing to the left (positive), else RotateRight; a bearing of exactly
    0 turns right unless ``left_if_ahead``."""
    left = bearing_deg >= 0 if left_if_ahead else bearing_deg > 0
    return base(BaseAction.ROTATE_LEFT if left else BaseAction.ROTATE_RIGHT)


def look(ctx: Context, down: bool) -> Decision | None:
    """LookDown/LookUp if the camera can tilt further that way (ALFRED: -30..60 degrees)."""
    pitch = ctx.inp.observation.camera_pitch_deg
    p = ctx.params
    too_low = down and pitch + p.pitch_step_deg > p.max_pitch_deg
    too_high = not down and pitch - p.pitch_step_deg < p.min_pitch_deg
    if too_low or too_high:
        return None
    return base(BaseAction.LOOK_DOWN if down else BaseAction.LOOK_UP)


def level_camera(ctx: Context) -> Decision | None:
    """Back to the walking pitch before moving on (markers need the floor in view)."""
    start = ctx.episode.initial_pitch
    pitch = ctx.inp.observation.camera_pitch_deg
    if start is None or abs(pitch - start) < ctx.params.pitch_step_deg:
        return None
    ctx.think(f"My camera is tilted ({pitch:.0f}° instead of {start:.0f}°); I level it before walking on.")
    return look(ctx, down=pitch < start)
