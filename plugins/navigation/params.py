"""Params of the navigation stages (import-light: registration reads them)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class FmmParams(BaseModel):
    """Parameters of the FMM local planner (the defaults match ALFRED's action space)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    dilation_cells: int = Field(2, ge=0, le=20, description="Obstacle dilation radius in map cells.")
    slow_band_cells: int = Field(
        4, ge=0, le=20, description="Width (cells) of the band beyond the dilation where travel is slow."
    )
    slow_speed: float = Field(0.35, gt=0, le=1, description="Relative speed in that band (1 = no penalty).")
    move_clearance_m: float = Field(
        0.2,
        ge=0,
        description="The middle and end of a move must be this far from mapped obstacles and bumps "
        "(cell centre to centre); relaxed when no move qualifies.",
    )
    point_tolerance_m: float = Field(
        0.25, gt=0, description="A point goal (marker) counts as reached within this distance."
    )
    category_tolerance_m: float = Field(
        1.0, gt=0, description="A category goal counts as reached within this distance of its cells."
    )
    move_step_m: float = Field(0.25, gt=0, description="Length of one MoveAhead in metres.")
    rotation_step_deg: float | None = Field(
        None,
        gt=0,
        le=180,
        description="Angle of one RotateLeft/RotateRight in degrees; None = the rotate_step_deg "
        "the environment makes public when it does, else 90.",
    )
    collision_width_m: float = Field(
        0.4, gt=0, description="Width of the strip blocked in front of the agent after a failed move."
    )
    collision_depth_m: float = Field(
        0.15, gt=0, description="Depth of that strip, ending one move ahead of the agent."
    )
    lookahead_cells: int = Field(
        5, ge=1, description="Steps of steepest descent that give the short-term goal (tie-breaks turns)."
    )
    crop_margin_m: float = Field(
        2.0, ge=0, description="Margin around the agent and goal of the window the FMM runs on."
    )
    agent_radius_cells: int = Field(1, ge=0, description="Radius around the agent's cell always treated as free.")
    held_object_clearance_m: float = Field(
        0.5,
        ge=0,
        description="Ignore mapped obstacles this close to where the agent stood while holding an object "
        "(the object in front of the camera is mapped as an obstacle); 0 disables. Bumps still count.",
    )
    reuse_field: bool = Field(
        True,
        description="Reuse the distance field of an earlier call whose FMM inputs (window, free cells, "
        "targets, slow band) were the same, bit for bit; the moves are the same either way, off only "
        "recomputes it every call.",
    )
    band_margin: float = Field(
        24.0,
        ge=0,
        description="March the distance field only up to the previous call's value at the agent plus this "
        "(travel time in cells), and march it everywhere when a free cell the move choice can read was "
        "left out; the moves are the same either way. 0 marches the whole window every call.",
    )
    max_no_progress: int = Field(
        8, ge=2, description="Calls without getting closer to the same goal before it is reported unreachable."
    )
