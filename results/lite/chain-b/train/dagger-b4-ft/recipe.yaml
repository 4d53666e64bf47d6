trainer: step_lite
name: dagger-b4-ft
seed: 0
description: ''
plugins: []
data:
  dataset: data/dagger600/round-04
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
  containers: true
  navigate: true
loss:
  cot: 0.5
  stream_b: 0.5
  where: 0.5
  container_choices: 8.0
  navigate_choice: 1.0
init:
  weights: runs/train/dagger-b2-ft/model.safetensors
  sha256: 50bbfcf721a8f355f1da7199a821936280cfc146ae6ee8a5cbdcff1bfce293a9
lr: 0.002
weight_decay: 0.05
batch_size: 64
epochs: 6
cot_forcing: 1.0
device: auto
threads: 2
out_dir: null
export: null
