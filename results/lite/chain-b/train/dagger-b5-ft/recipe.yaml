trainer: step_lite
name: dagger-b5-ft
seed: 0
description: ''
plugins: []
data:
  dataset: data/dagger600/round-05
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
  weights: runs/train/dagger-b4-ft/model.safetensors
  sha256: b170ab136cec93b1e4748c3390c206e80550897f4f2c5fc65db81f189d2f6a54
lr: 0.002
weight_decay: 0.05
batch_size: 64
epochs: 6
cot_forcing: 1.0
device: auto
threads: 2
out_dir: null
export: null
