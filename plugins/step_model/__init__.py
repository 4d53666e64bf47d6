"""The STEP model on Qwen2.5-VL: what the planner (:mod:`step_plugins.vlm`) and the trainer
(:mod:`step_plugins.learning`) both need, below both of them.

* :mod:`.model` — the dual-stream model and its config (eq. 4–6), registered with transformers'
  Auto classes;
* :mod:`.processor` — the image-only processor;
* :mod:`.checkpoint` — "is this a STEP checkpoint" and ``init_step_checkpoint``;
* :mod:`.chat` — chats as model inputs (the planner's prompts and the trainer's samples);
* :mod:`.cli` — ``step-model init``;
* :mod:`.tiny` — tiny random checkpoints with the real file layout, for tests.

Importing the package registers the STEP model with transformers' Auto classes, so
``AutoConfig``/``AutoModel``/``AutoModelForImageTextToText.from_pretrained`` load a STEP
checkpoint. It registers no stage and imports only the core, torch and transformers.
"""

from . import model as _model  # noqa: F401  (the Auto-class registration)
