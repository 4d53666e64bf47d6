"""Params of the planning stages (import-light: registration reads them)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class RulesParams(BaseModel):
    """Parameters of the rule-based task decomposer."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    use_step_instructions: bool = Field(
        False,
        description="Parse the episode's step-by-step sentences (info['step_instructions'] or info['steps']) "
        "when present, instead of the goal instruction.",
    )


class HeuristicParams(BaseModel):
    """Parameters of the weight-free heuristic planner."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    reach_m: float = Field(
        1.45, gt=0, le=1.5, description="An interaction target's nearest visible part must be this close to the camera."
    )
    navigate_done_m: float = Field(
        1.0, gt=0, description="A navigate subgoal is done when its target is visible this close (horizontal)."
    )
    min_target_pixels: int = Field(8, ge=1, description="Pixels a category needs to count as visible.")
    marker_standoff_m: float = Field(
        0.6, ge=0, description="Preferred distance between a chosen marker and a visible target."
    )
    frontier_radius_m: float = Field(1.0, gt=0, description="Radius around a marker counted for unexplored area.")
    max_interaction_retries: int = Field(
        3, ge=0, description="Failed tries of one interaction before the planner repositions or gives it up."
    )
    max_scan_rotations: int = Field(
        4, ge=0, description="Rotations in place to look around before walking when nothing is known."
    )
    search_after_explores: int = Field(
        8, ge=0, description="Exploration decisions without finding an object before opening containers to look inside."
    )
    max_prior_trips: int = Field(
        6, ge=0, description="Trips per subgoal to mapped places where the target usually is, before exploring."
    )
    min_pitch_deg: float = Field(-30.0, description="Highest the camera can look (negative = up), ALFRED's limit.")
    max_pitch_deg: float = Field(60.0, description="Lowest the camera can look (degrees down), ALFRED's limit.")
    max_subgoal_decisions: int = Field(
        40, ge=1, description="Decisions spent on one subgoal before it is skipped (stop)."
    )
