# Ablation: no markers and no map for the planner: it sees the segmented view only and
# answers with base actions and interactions (one low-level action per planner call).
extends: heuristic.yaml
name: rgb-only
marker_prompter: null
map_renderer: null
mapper: null
local_planner: null
