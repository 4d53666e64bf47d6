"""The `heuristic` planner: a weight-free spatial reasoner that thinks out loud.

It reads what a model would read — the subgoal, the segmented view with its depth, the
numbered markers, the Annotated Semantic Map (its labels) and the semantic map behind it —
and writes a short chain of thought (what is visible, where the target is relative to the
agent, which marker leads there and why) before one decision:

* the target is visible and in reach -> the subgoal's interaction (or ``stop`` for navigate);
* visible but far -> the marker nearest to it (at a stand-off), else ``navigate`` to it;
* on the map but not in view -> ``navigate`` to its cells, or turn to face it when close;
* unknown -> look around once, then the marker that leads to the most unexplored space.

Without markers it falls back to base actions; without a rendered map it ignores what the
map knows about targets (the planner did not "see" the map).

Modules: ``planner`` (the stage: memory and dispatch), ``memory`` (what lasts the episode,
what lasts a subgoal), ``context`` (one decision's inputs, memory and the environment's
vocabulary), ``outcome`` (what the last decision's outcome teaches, read from its failure
code), ``targets`` (the subgoal's target and where it is),
``view`` (what the view shows), ``moves`` (base actions: turn towards, step, tilt),
``routes`` (getting to a place), ``interact``, ``approach``, ``search`` (usual places,
closed containers), ``explore``.
"""

from __future__ import annotations

from .planner import HeuristicPlanner, build
from .targets import target_of

__all__ = ["HeuristicPlanner", "build", "target_of"]
