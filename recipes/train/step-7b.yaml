# The paper's fine-tuning (Sec. 4): Qwen2.5-VL-7B-Instruct (or a STEP checkpoint made by
# `step-model init`), vision encoder(s) frozen, LLM + projectors + boundary tokens trained,
# 2 epochs over 80 % of STEP-CoT at global batch 128, lr 1e-5 with warm-up and cosine decay,
# bf16 and gradient checkpointing.
#
# A 7B model in fp32 master weights with AdamW needs ~16 bytes per parameter (~112 GB), more than
# one 80 GB GPU: FSDP shards it over the processes. With freeze.policy=lora it fits one GPU.
#
#   1 GPU (LoRA):   step-train recipes/train/step-7b.yaml freeze.policy=lora distributed=ddp batch_size=4
#   8 GPUs:         torchrun --nproc_per_node=8 -m step_plugins.learning.train_cli recipes/train/step-7b.yaml
#                   (global batch 128 = 8 GPUs × batch_size 4 × 4 accumulation steps)
#   2 nodes × 8:    on each node:
#                   torchrun --nnodes=2 --nproc_per_node=8 --rdzv_backend=c10d --rdzv_endpoint=HOST:29500 \
#                     --rdzv_id=step7b -m step_plugins.learning.train_cli recipes/train/step-7b.yaml
#                   (HOST: the first node's address; the run folder must be on a shared file system)
#   after a preemption: the same command with --resume
name: step-7b
seed: 0
model: Qwen/Qwen2.5-VL-7B-Instruct     # or a STEP checkpoint folder
data:
  datasets: [data/stepcot]
  train_part: train
  eval_part: heldout
  streams: [A, B]
  max_tokens: 4096
  num_workers: 4
freeze: {policy: paper}
lora: {r: 64, alpha: 128, dropout: 0.05}
optimizer: {lr: 1.0e-5, weight_decay: 0.0, betas: [0.9, 0.999], max_grad_norm: 1.0}
schedule: {warmup_ratio: 0.03, min_lr_ratio: 0.0}
batch_size: 4
global_batch: 128
epochs: 2
checkpoint_every: 500
keep_checkpoints: 2
eval: {every: 500, samples: 512, generate: 64, max_new_tokens: 256}
precision: bf16
gradient_checkpointing: true
distributed: fsdp
