# STEP-7B served by vLLM or SGLang behind an OpenAI-compatible API (see docs/models.md):
#   vllm serve /models/STEP-7B --served-model-name step-7b --limit-mm-per-prompt '{"image": 2}'
#   step-run recipes/step-7b-served.yaml
# The API key (if the server wants one) is read from $OPENAI_API_KEY (planner.params.api_key_env).
extends: full.yaml
name: step-7b-served
description: >
  SAPIEN valid_unseen; oracle segmentation, Set-of-Mark markers, voxel map, Annotated Semantic
  Map, FMM; STEP-7B behind an OpenAI-compatible server breaks the task down and plans markers
  with a chain of thought.
task_decomposer: {type: vlm, params: {backend: planner}}
planner:
  type: openai
  params:
    base_url: http://127.0.0.1:8000/v1
    model: step-7b
    api_key_env: OPENAI_API_KEY
    timeout_s: 120
    max_retries: 3
    generation: {max_new_tokens: 512, temperature: 0.0}
    prompt: {use_rgb: true, use_markers: true, use_map: true, use_cot: true}
