# Each default stage swapped for an installed alternative, on both test splits.
#   step-sweep recipes/sweeps/stages.yaml run.episodes=40
# Alternatives that need weights are listed commented out: give them a model and uncomment.
name: stages
description: every default stage against an alternative, seen and unseen
splits: [test_unseen, test_seen]
overrides: [run.workers=2, run.episodes=null]
cells:
  - {name: default, recipe: ../full.yaml}
  - {name: segmenter-noisy, recipe: ../full.yaml, overrides: ["segmenter={type: noisy, params: {base: gt}}"]}
  - {name: decomposer-oracle, recipe: ../full.yaml, overrides: ["task_decomposer={type: oracle}"]}
  - {name: renderer-focus-only, recipe: ../full.yaml, overrides: [map_renderer.params.focus_only=true]}
  - {name: planner-expert, recipe: ../full.yaml, overrides: ["planner={type: expert}"]}
  # - {name: segmenter-grounded-sam, recipe: ../full.yaml, overrides: ["segmenter={type: grounded_sam, params: {detector: /models/grounding-dino-tiny, sam: /models/sam-vit-base}}"]}
  # - {name: decomposer-vlm, recipe: ../step-7b.yaml, overrides: ["planner={type: heuristic}"]}   (the vlm decomposer with its own backend: docs/models.md)
  # - {name: planner-qwen-vl, recipe: ../step-7b.yaml}
