trainer: step_lite
name: dagger-r8-navigate-mapped
seed: 0
description: ''
plugins: []
data:
  dataset: data/dagger600
  train_part: train
  eval_part: heldout
  labels: all
  walk_to_mapped: true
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
  containers: true
  navigate: true
loss:
  cot: 0.5
  stream_b: 0.5
  where: 0.5
  container_choices: 8.0
  navigate_choice: 1.0
lr: 0.002
weight_decay: 0.0001
batch_size: 64
epochs: 8
cot_forcing: 1.0
device: auto
threads: 2
out_dir: null
export: null
