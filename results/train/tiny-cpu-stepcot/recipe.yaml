name: tiny
seed: 0
description: ''
plugins: []
model: /tmp/trn/tiny
local_files_only: true
encoder: null
data:
  datasets:
  - /tmp/trn/stepcot
  train_part: train
  eval_part: heldout
  streams:
  - A
  - B
  max_tokens: null
  num_workers: 0
freeze:
  policy: paper
lora:
  r: 16
  alpha: 32.0
  dropout: 0.0
  target_modules:
  - q_proj
  - k_proj
  - v_proj
  - o_proj
  - gate_proj
  - up_proj
  - down_proj
optimizer:
  lr: 0.002
  weight_decay: 0.0
  betas:
  - 0.9
  - 0.999
  eps: 1.0e-08
  max_grad_norm: 1.0
schedule:
  warmup_steps: 2
  warmup_ratio: 0.03
  min_lr_ratio: 0.1
batch_size: 4
global_batch: 16
epochs: 2.0
max_steps: null
checkpoint_every: 14
keep_checkpoints: 2
eval:
  every: 14
  samples: 32
  generate: 8
  max_new_tokens: 96
precision: fp32
gradient_checkpointing: false
distributed: ddp
save_model: true
out_dir: /tmp/trn/real
