"""Parameters of the ``step_lite`` planner (no torch import: the registry reads them cheaply)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from step_plugins.vlm.params import PromptParams


class EnsembleMember(BaseModel):
    """One more network that decides with the planner's own ``weights`` (:mod:`step_plugins.lite.ensemble`)."""

    model_config = ConfigDict(extra="forbid")

    weights: str = Field(description="a STEP-lite .safetensors file of the same network as `weights`")
    sha256: str | None = Field(None, description="its expected SHA-256 (checked when given)")


class StepLiteParams(BaseModel):
    """Which weights to load (default: the shipped ones, checked by hash) and how to run them."""

    model_config = ConfigDict(extra="forbid")

    weights: str | None = Field(None, description="a STEP-lite .safetensors file (default: the shipped weights)")
    sha256: str | None = Field(None, description="expected SHA-256 of `weights` (checked when given)")
    ensemble: list[EnsembleMember] = Field(default_factory=list, description="more networks of the same kind "
                                           "that decide together with `weights`: the mean of their "
                                           "log-probabilities (empty: `weights` alone)")
    device: Literal["cpu", "cuda"] = Field("cpu", description="where the network runs")
    threads: int | None = Field(1, ge=1, description="torch CPU threads (1 suits one episode per worker)")
    avoid_failed: bool = Field(True, description="rule out, at the next call, the decision that just failed "
                                                 "(same marker, base action or interaction)")
    temperature: float = Field(0.0, ge=0.0, le=5.0, description="0: argmax; above 0: draw the choice and the "
                                                               "marker at this temperature (seeded per episode)")
    seed: int = Field(0, description="added to the episode seed for draws")
    min_container_pixels: int = Field(8, ge=1, description="with a model that opens and closes containers: the "
                                                           "pixels of the segmentation a category needs to count "
                                                           "as in view, and so as one it may open or close (and "
                                                           "the subgoal's object, with interact_in_reach)")
    container_reach_m: float | None = Field(1.45, gt=0, description="with a model that opens and closes containers: "
                                                                    "only pixels the depth puts this close count "
                                                                    "(the heuristic's reach_m; null: any distance)")
    interact_in_reach: bool = Field(False, description="rule out the subgoal's interaction unless the segmentation "
                                                       "shows its object on min_container_pixels pixels within "
                                                       "container_reach_m (the heuristic's test before it acts)")
    remember_openings: bool = Field(False, description="with a model that opens and closes containers: no opening "
                                                       "of a container near here that the agent's own opening or "
                                                       "an 'already' answer showed open, no closing of one shown closed")
    avoid_repeats: bool = Field(True, description="rule out, back in a state (pose, heading, pitch, held object) "
                                                   "of the same subgoal, the decisions taken there before: an "
                                                   "argmax policy would repeat them, and a pair of states can hold "
                                                   "it until the step limit")
    stop_without_subgoal: bool = Field(True, description="stop when the task breakdown gives no subgoal: the "
                                                          "network learned every decision for a subgoal and has "
                                                          "nothing to pursue without one")
    walk_once: bool = Field(True, description="with a model that walks to mapped categories: to each category at "
                                              "most once per subgoal (another walk there shows nothing new)")
    marginal_choices: bool = Field(False, description="weigh each choice that names a category (open, close, "
                                                      "navigate) by the probability its head leaves to the "
                                                      "categories the rules allow: a walk whose likely destinations "
                                                      "are all ruled out gives way to the next best choice")
    fetch_another: bool = Field(False, description="while a subgoal fetches another object of a category the "
                                                   "agent put down (step_plugins.lite.placed): no stop at and no "
                                                   "pickup of the one it put down; the pickup aims at another in view")
    remember_pitch_limits: bool = Field(False, description="rule out a look (LookUp, LookDown) at a camera pitch "
                                                           "where it failed at the camera's limit before in the "
                                                           "episode, wherever the agent stands")
    move_clear_m: float | None = Field(None, gt=0, description="rule out MoveAhead when the view shows something in "
                                                               "the way nearer than this (m; the heuristic's "
                                                               "clear-floor test); null: never")
    final_stop_m: float | None = Field(None, gt=0, description="rule out the stop of a navigate that ends the plan "
                                                               "(ObjectNav's) unless the segmentation shows its target "
                                                               "within this horizontal distance by depth (m; the "
                                                               "heuristic's navigate_done_m is 1.0); null: never")
    prompt: PromptParams = Field(default_factory=PromptParams,
                                 description="the prompt whose images the model reads (as the data engine made them)")
