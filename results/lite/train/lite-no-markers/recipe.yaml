trainer: step_lite
name: lite-no-markers
seed: 0
description: ''
plugins: []
data:
  dataset: data/stepcot
  train_part: train
  eval_part: heldout
  labels: base
model:
  width: 32
  hidden: 128
  use_map: true
  use_markers: false
loss:
  cot: 0.5
  stream_b: 0.5
lr: 0.002
weight_decay: 0.0001
batch_size: 64
epochs: 8
device: auto
threads: 2
out_dir: null
export: null
