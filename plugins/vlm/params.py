"""Parameter models of the model-backed stages (pydantic only: cheap to import)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

Dtype = Literal["auto", "float32", "bfloat16", "float16"]
FallbackAction = Literal["RotateLeft", "RotateRight", "MoveAhead"]


class PromptParams(BaseModel):
    """What the planner prompt contains: the paper's ablation ladder (Tab. 3) as switches.

    ``use_rgb=False`` is the text-only base row; ``use_markers`` swaps the raw view for the
    prompted view and adds markers to the action space; ``use_map`` adds the Annotated
    Semantic Map as a second image; ``use_cot`` asks for reasoning before the decision.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    use_rgb: bool = Field(True, description="show the egocentric view (raw or prompted)")
    use_markers: bool = Field(True, description="show the marker-prompted view and allow 'Marker N'")
    use_map: bool = Field(True, description="show the rendered semantic map as a second image")
    use_cot: bool = Field(True, description="ask for a chain of thought before the decision")
    history_length: int = Field(8, ge=0, description="how many past decisions the prompt lists")
    max_image_side: int = Field(
        640, ge=28, description="images are downscaled so their longer side is at most this"
    )
    list_markers: bool = Field(True, description="list the visible marker ids in the text")


class GenerationParams(BaseModel):
    """Decoding parameters shared by both backends."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    max_new_tokens: int = Field(512, ge=1, description="most tokens one answer may have")
    temperature: float = Field(0.0, ge=0.0, description="0 = greedy decoding")
    top_p: float = Field(1.0, gt=0.0, le=1.0, description="nucleus sampling mass (temperature > 0)")
    top_k: int = Field(0, ge=0, description="top-k sampling (temperature > 0); 0 = off")
    seed: int = Field(0, description="sampling seed, offset by each episode's seed")


class QwenVLBackendParams(BaseModel):
    """A Qwen2.5-VL checkpoint run in-process through transformers."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    model: str = Field(
        "",
        description="local checkpoint folder or hub id, e.g. Qwen/Qwen2.5-VL-7B-Instruct (required)",
    )
    dtype: Dtype = Field("auto", description="weights dtype; auto = bfloat16 on CUDA, float32 on CPU")
    device: str = Field("auto", pattern=r"^(auto|cpu|cuda(:\d+)?)$", description="auto, cpu, cuda or cuda:N")
    attn_implementation: str | None = Field(
        None, description="transformers attention kernel (e.g. sdpa, flash_attention_2); None = default"
    )
    min_pixels: int | None = Field(None, ge=1, description="image processor min_pixels override")
    max_pixels: int | None = Field(None, ge=1, description="image processor max_pixels override")
    local_files_only: bool = Field(False, description="never contact the hub when loading")


class OpenAIBackendParams(BaseModel):
    """An OpenAI-compatible chat-completions server (vLLM, SGLang, ...)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    base_url: str = Field(
        "http://127.0.0.1:8000/v1", pattern=r"^https?://", description="server URL up to /v1"
    )
    model: str = Field("", description="served model name, as the server lists it (required)")
    api_key_env: str = Field(
        "OPENAI_API_KEY", description="environment variable holding the API key (unset = no auth)"
    )
    timeout_s: float = Field(120.0, gt=0, description="per-request timeout in seconds")
    max_retries: int = Field(3, ge=0, le=10, description="retries on 429, 5xx and connection errors")
    backoff_s: float = Field(1.0, ge=0, description="first retry delay; doubles each retry")


class QwenVLPlannerParams(QwenVLBackendParams):
    """The ``qwen_vl`` planner: Qwen2.5-VL through transformers, prompted with the paper's inputs."""

    generation: GenerationParams = Field(default_factory=GenerationParams, description="decoding")
    prompt: PromptParams = Field(default_factory=PromptParams, description="prompt contents")
    fallback_action: FallbackAction = Field(
        "RotateLeft", description="base action taken when the answer cannot be parsed (counted as a parse failure)"
    )


class OpenAIPlannerParams(OpenAIBackendParams):
    """The ``openai`` planner: the same prompts sent to an OpenAI-compatible server."""

    generation: GenerationParams = Field(default_factory=GenerationParams, description="decoding")
    prompt: PromptParams = Field(default_factory=PromptParams, description="prompt contents")
    fallback_action: FallbackAction = Field(
        "RotateLeft", description="base action taken when the answer cannot be parsed (counted as a parse failure)"
    )


class VLMDecomposerParams(BaseModel):
    """The ``vlm`` task decomposer: asks a model for a numbered list of primitive subgoals.

    ``backend`` picks the model: ``planner`` (default) uses the recipe's ``qwen_vl`` or
    ``openai`` planner's own backend (one model, configured once); ``qwen_vl`` / ``openai`` use
    the settings given here (a planner with the same settings still shares the loaded model).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    backend: Literal["planner", "qwen_vl", "openai"] = Field("planner", description="which backend answers")
    qwen_vl: QwenVLBackendParams = Field(default_factory=QwenVLBackendParams, description="qwen_vl backend")
    openai: OpenAIBackendParams = Field(default_factory=OpenAIBackendParams, description="openai backend")
    generation: GenerationParams = Field(
        default_factory=lambda: GenerationParams(max_new_tokens=256), description="decoding"
    )
    max_subgoals: int = Field(32, ge=1, description="subgoals beyond this many are dropped")


class GroundedSAMParams(BaseModel):
    """The ``grounded_sam`` segmenter: GroundingDINO boxes for text prompts, SAM masks in them."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    detector: str = Field(
        "IDEA-Research/grounding-dino-tiny", description="GroundingDINO checkpoint: hub id or local folder"
    )
    sam: str = Field("facebook/sam-vit-base", description="SAM checkpoint: hub id or local folder")
    traversable_prompts: dict[str, str] = Field(
        default_factory=lambda: {"ground": "Floor", "carpet": "Carpet"},
        description="text prompt -> structural category for the traversability mask",
    )
    categories: list[str] | None = Field(
        None, description="object vocabulary; None = the environment's vocabulary"
    )
    box_threshold: float = Field(0.35, ge=0, le=1, description="min box score to keep a detection")
    text_threshold: float = Field(0.25, ge=0, le=1, description="min token score for a phrase to count")
    nms_iou: float = Field(0.5, gt=0, le=1, description="IoU above which a same-class box is dropped")
    max_detections: int = Field(64, ge=1, description="most object boxes passed to SAM per image")
    mask_threshold: float = Field(0.0, description="SAM logit threshold for a mask pixel")
    max_prompt_tokens: int = Field(
        200, ge=8, description="object phrases are split into prompts of at most this many tokens"
    )
    device: str = Field("auto", pattern=r"^(auto|cpu|cuda(:\d+)?)$", description="auto, cpu, cuda or cuda:N")
    dtype: Dtype = Field("float32", description="weights dtype; auto = float16 on CUDA, float32 on CPU")
    local_files_only: bool = Field(False, description="never contact the hub when loading")
