# The learned Tab. 3 ladder's models (docs/step-lite.md, "The learned ladder"): round 0 of
# data/sight600 (the teacher alone, the first step of recipes/chains/step-lite.yaml), then one
# model per row, each trained from scratch on it with recipes/train/step-lite-sight.yaml minus
# one part more than the row above. The frozen recipes in the records hold the overrides:
#   ladder-full         (+ Stream B)  the shipped model's recipe, on round 0 only
#   ladder-no-stream-b  (+ CoT)       loss.stream_b=0
#   ladder-no-cot       (+ map)       and loss.cot=0 loss.where=0 model.cot_condition=false model.where=false
#   ladder-no-map       (+ markers)   and model.use_map=false
#   ladder-view-only    (view only)   and model.use_markers=false data.labels=base
#   ladder-view-only-no-walk          ladder-view-only and model.navigate=false data.walk_to_mapped=false
#                                     data.search_rule=false (no walk to a mapped category either)
#   ladder-full-seed1                 ladder-full with seed=1 (how much a row moves with the seed)
#   ladder-no-stream-b-seed1          ladder-no-stream-b with seed=1
# Run it before the shipped chain, or into a fresh clone: its trainings read data/sight600 with
# round 0 alone (scripts/lite_chain.py refuses a dataset holding later rounds).
#   .venv/bin/python scripts/lite_chain.py recipes/chains/lite-ladder.yaml
#   step-sweep recipes/sweeps/lite-ladder.yaml
description: round 0 of data/sight600 and the learned ladder's models (one per row of Tab. 3)
steps:
  - {kind: data, record: results/lite/sight/data/round-00}
  - {kind: train, record: results/lite/ladder/train/ladder-full}
  - {kind: train, record: results/lite/ladder/train/ladder-no-stream-b}
  - {kind: train, record: results/lite/ladder/train/ladder-no-cot}
  - {kind: train, record: results/lite/ladder/train/ladder-no-map}
  - {kind: train, record: results/lite/ladder/train/ladder-view-only}
  - {kind: train, record: results/lite/ladder/train/ladder-view-only-no-walk}
  - {kind: train, record: results/lite/ladder/train/ladder-full-seed1}
  - {kind: train, record: results/lite/ladder/train/ladder-no-stream-b-seed1}
