# A smoke run: a tiny Qwen2.5-VL on a small step-data dataset, on CPU, in seconds.
#   python -m step_plugins.vlm.tiny /tmp/tiny                      (random tiny checkpoints)
#   step-data recipes/data/stepcot.yaml run.episodes=4 run.out_dir=data/try
#   step-train recipes/train/tiny.yaml model=/tmp/tiny/qwen_vl data.datasets=[data/try]
# Two processes (gloo on CPU, DDP):
#   torchrun --nproc_per_node=2 -m step_plugins.learning.train_cli recipes/train/tiny.yaml model=... data.datasets=[...]
name: tiny
seed: 0
model: null          # a checkpoint folder, given on the command line
data:
  datasets: []       # dataset folders made by step-data, given on the command line
  streams: [A, B]
freeze: {policy: paper}
optimizer: {lr: 2.0e-3, weight_decay: 0.0, max_grad_norm: 1.0}
schedule: {warmup_steps: 2, min_lr_ratio: 0.1}
batch_size: 2
global_batch: 8
epochs: 4
checkpoint_every: 4
eval: {every: 8, samples: 16, generate: 4, max_new_tokens: 32}
precision: fp32
gradient_checkpointing: false
