# Ablation: the planner is not shown the Annotated Semantic Map (the mapper still feeds the
# local planner's occupancy); the heuristic then knows only what is in view.
extends: heuristic.yaml
name: no-map
map_renderer: null
