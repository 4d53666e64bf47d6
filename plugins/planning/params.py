"""Params of the planning stages (import-light: registration reads them)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class RulesParams(BaseModel):
    """Parameters of the rule-based task decomposer."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    use_step_instructions: bool = Field(
        False,
        description="Parse the episode's step-by-step sentences (Episode.step_instructions) "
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
    max_decisions_without_subgoal: int = Field(
        6, ge=0, description="Exploration decisions taken when there is no subgoal (no decomposer) before stopping."
    )
    pitch_step_deg: float = Field(
        15.0,
        gt=0,
        description="Camera tilt of one LookUp/LookDown; a tilt this far from the walking pitch is levelled.",
    )
    default_walking_pitch_deg: float = Field(
        30.0, description="Walking pitch assumed when looking into an opened container before any pitch was seen."
    )
    # turning to face things
    face_tolerance_deg: float = Field(
        40.0,
        gt=0,
        description="Bearing beyond which the agent turns to face a target before stepping, looking or tilting.",
    )
    aim_tolerance_deg: float = Field(
        20.0, gt=0, description="Bearing beyond which a visible target that walking did not bring closer is turned to."
    )
    max_turns_to_face: int = Field(
        3, ge=0, description="Turns per subgoal to face a mapped target next to the agent that is out of view."
    )
    # looking up and down
    max_surface_looks: int = Field(
        2, ge=0, description="LookDowns per subgoal searching for a surface to put a held object on."
    )
    max_near_looks_down: int = Field(
        2, ge=0, description="LookDowns per subgoal for a mapped target next to the agent that is out of view."
    )
    max_near_looks_up: int = Field(
        2, ge=0, description="LookUps that follow the LookDowns when the target still is not in view."
    )
    max_retry_tilts: int = Field(
        2, ge=0, description="Camera tilts per subgoal to retry an interaction the environment said was not visible."
    )
    max_inside_looks: int = Field(
        3, ge=0, description="Camera tilts to look into a container just opened while searching."
    )
    # getting to places
    near_margin_m: float = Field(
        0.3, ge=0, description="A mapped target or container this much beyond reach still counts as next to the agent."
    )
    max_navigate_failures: int = Field(
        2, ge=1, description="Failed navigates to a category (per subgoal) before it is approached by markers/turns."
    )
    navigate: bool = Field(
        True, description="Decide `navigate <category>` (the local planner walks to a mapped category); false: head "
        "for places with markers and turns only, the point-level action space of STEP's VLM planner.",
    )
    max_near_tries: int = Field(
        8, ge=0, description="Decisions next to a mapped target out of view that may still try a marker near it."
    )
    unreachable_retry_after: int = Field(
        6, ge=0, description="Decisions heading for an unreachable mapped target after which navigate is tried again."
    )
    near_marker_slack_m: float = Field(
        0.6, ge=0, description="A marker tried next to a mapped target may be this much farther from it than the agent."
    )
    marker_min_gain_m: float = Field(
        0.2, ge=0, description="A marker towards a goal must be at least this much closer to it than the agent."
    )
    marker_too_close_m: float = Field(
        0.3, ge=0, description="A marker closer than this to the goal is penalised (it would stand in the way)."
    )
    marker_too_close_penalty: float = Field(
        1.0, ge=0, description="Score penalty (m) of a marker closer than marker_too_close_m to the goal."
    )
    blocked_radius_m: float = Field(
        0.3, ge=0, description="Markers within this of a point the local planner could not reach are never chosen."
    )
    # exploring
    revisit_radius_m: float = Field(
        0.75, ge=0, description="A marker within this of a point already walked to counts as a revisit."
    )
    explore_reach_weight: float = Field(
        0.3, description="Exploration score per metre from the agent to the marker (favours going far)."
    )
    explore_frontier_weight: float = Field(
        0.5, description="Exploration score lost per metre from the marker to the explored area's frontier."
    )
    explore_revisit_penalty: float = Field(
        2.0, description="Exploration score lost per earlier walk to (near) the marker."
    )
    approach_clear_m: float = Field(
        0.6, ge=0, description="Without markers: clear floor ahead needed to step towards a visible target."
    )
    explore_clear_m: float = Field(
        1.0, ge=0, description="Without markers: clear floor ahead needed to step ahead while exploring."
    )
    # where things are
    placed_match_m: float = Field(
        1.5, ge=0, description="An object seen this close to where it was put down marks the place it was put."
    )
    sighting_match_m: float = Field(
        1.0, ge=0, description="A container in view within this of a mapped one is taken to be that container."
    )
    region_match_m: float = Field(
        0.6, ge=0, description="Two points whose nearest mapped regions of a category lie this close share the region."
    )
    searched_match_m: float = Field(
        0.6, ge=0, description="A container within this of one already searched is not searched again."
    )
    checked_match_m: float = Field(
        1.0, ge=0, description="A usual place within this of one already checked is skipped."
    )
    usual_place_min_m: float = Field(
        1.0, ge=0, description="A usual place closer than this to the agent is skipped (the agent stands at it)."
    )
    checked_arrival_m: float = Field(
        2.0, ge=0, description="After navigating to a usual place, the nearest one within this counts as checked."
    )
    usual_instances: int = Field(
        3, ge=1, description="Nearest mapped instances of each usual place considered per decision."
    )
    usual_rank_penalty_m: float = Field(
        1.5, ge=0, description="Score penalty (m) per rank of a usual place (the most likely place first)."
    )
    unusual_container_penalty_m: float = Field(
        2.0, ge=0, description="Score penalty (m) of a container that is not a usual place of the target."
    )
    max_container_view_tries: int = Field(
        4, ge=0, description="Decisions next to a container out of view before it is skipped."
    )
    untiltable_near_tries: int = Field(
        99,
        ge=0,
        description="Near-tries count set when the camera cannot tilt down to a container next to the agent: "
        "above max_container_view_tries, so it is skipped next time (the count is shared with mapped targets).",
    )


class WordNetParams(BaseModel):
    """Parameters of the WordNet task decomposer."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    use_step_instructions: bool = Field(
        False,
        description="Parse the episode's step-by-step sentences (Episode.step_instructions), each rewritten "
        "into known words, when present, instead of the goal instruction.",
    )
    data_dir: str | None = Field(
        None,
        description="nltk data folder to read WordNet from (prepared there from Debian's /usr/share/wordnet "
        "on first use); None: <python prefix>/share/nltk_data.",
    )
