# STEP-7B: the full pipeline with a Qwen2.5-VL checkpoint as the point-level planner.
# The checkpoint is required (a local folder or a hub id; nothing is downloaded unless allowed):
#   step-run recipes/step-7b.yaml planner.params.model=/models/STEP-7B
#   step-run recipes/step-7b.yaml planner.params.model=Qwen/Qwen2.5-VL-7B-Instruct   (base model row)
# Paper-style perception instead of oracle segmentation (GroundingDINO + SAM checkpoints):
#   ... segmenter.type=grounded_sam segmenter.params.detector=/models/grounding-dino-base \
#       segmenter.params.sam=/models/sam-vit-huge
# The model also breaks the instruction into subgoals (task_decomposer vlm, sharing the planner's
# model); the rule-based parser instead: task_decomposer.type=rules; ground truth: ...type=oracle.
# Ablation ladder (Tab. 3): planner.params.prompt.use_cot=false, ...use_map=false,
#   ...use_markers=false, ...use_rgb=false.  A served model instead: recipes/step-7b-served.yaml.
# Without weights, a tiny random checkpoint runs the same code path (answers are noise):
#   python -m step_plugins.vlm.tiny /tmp/tiny && step-run recipes/step-7b.yaml planner.params.model=/tmp/tiny/qwen_vl
extends: full.yaml
name: step-7b
description: >
  SAPIEN valid_unseen; oracle segmentation, Set-of-Mark markers, voxel map, Annotated Semantic
  Map, FMM; Qwen2.5-VL (STEP-7B) breaks the task down and plans markers with a chain of thought.
task_decomposer: {type: vlm, params: {backend: planner}}
planner:
  type: qwen_vl
  params:
    model: ""            # required: local checkpoint folder or hub id
    dtype: auto          # bfloat16 on CUDA, float32 on CPU
    device: auto
    generation: {max_new_tokens: 512, temperature: 0.0}
    prompt: {use_rgb: true, use_markers: true, use_map: true, use_cot: true}
