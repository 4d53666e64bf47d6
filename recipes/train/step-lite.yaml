# STEP-lite, the first form: the small pointing planner trained on the expert's STEP-CoT data from
# `train` layouts only (it was the shipped model until 2026-12-25; docs/step-lite.md). The shipped
# weights now come from the DAgger chain recipes/chains/step-lite.yaml (scripts/lite_chain.py),
# whose models extend this recipe (step-lite-search.yaml, ..., step-lite-sight.yaml).
#   step-data recipes/data/stepcot.yaml                    (the dataset, data/stepcot, ~20 min)
#   step-train recipes/train/step-lite.yaml                (about 19 min on 2 shared CPU cores)
#   step-train recipes/train/step-lite.yaml device=cuda    (on a GPU: same recipe, faster)
# Ablations (Tab. 3 style), each the same recipe minus one input or one kind of data
# (recipes/sweeps/lite.yaml runs them against the shipped model and the heuristic):
#   step-train recipes/train/step-lite.yaml name=lite-no-map model.use_map=false
#   step-train recipes/train/step-lite.yaml name=lite-no-markers model.use_markers=false data.labels=base
#   step-train recipes/train/step-lite.yaml name=lite-no-cot loss.cot=0
#   step-train recipes/train/step-lite.yaml name=lite-no-stream-b loss.stream_b=0
trainer: step_lite
name: step-lite
seed: 0
data:
  dataset: data/stepcot
  train_part: train      # 160 train-layout episodes
  eval_part: heldout     # the other 40 (by episode hash): picks the best epoch
  labels: all
model: {width: 32, hidden: 128, use_map: true, use_markers: true}
loss: {cot: 0.5, stream_b: 0.5}
lr: 2.0e-3
weight_decay: 1.0e-4
batch_size: 64
epochs: 8
device: auto
threads: 2
export: null           # the shipped file is the chain's last model
