trainer: step_lite
name: dagger-s3-ft
seed: 0
description: ''
plugins: []
data:
  dataset: data/sight600/round-03
  train_part: train
  eval_part: heldout
  labels: all
  walk_to_mapped: true
  search_rule: true
model:
  width: 32
  hidden: 128
  use_map: true
  use_markers: true
  where: true
  failure_inputs: true
  cot_condition: true
  plan_position: true
  visits: true
  subgoal_age: false
  search_age: true
  mapped: true
  memory: true
  tilt: true
  sight: true
  containers: true
  navigate: true
loss:
  cot: 0.5
  stream_b: 0.5
  where: 0.5
  container_choices: 8.0
  navigate_choice: 1.0
init:
  weights: runs/train/dagger-s2-sight/model.safetensors
  sha256: 973ee268767184ce80c9a68697bd39f2e7e0789bb9996b2ad2bc81ce4ae1471b
lr: 0.002
weight_decay: 0.05
batch_size: 64
epochs: 6
cot_forcing: 1.0
device: auto
threads: 2
out_dir: null
export: null
