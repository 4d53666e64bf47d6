"""Tiny random checkpoints with the real file layout, for tests and smoke runs without weights.

:func:`build_tiny_qwen_vl` writes a stock Qwen2.5-VL folder (config, safetensors weights,
tokenizer, image-processor config, chat template) that loads through exactly the code a real
checkpoint takes (``from_pretrained`` on a path); :func:`build_tiny_step` turns one into a STEP
checkpoint with :func:`~step_plugins.step_model.checkpoint.init_step_checkpoint`, the path a real
one takes. The models are random: their answers are noise, which the parser turns into its
fallback action — unless ``answer`` is given: the Qwen builder then writes a ``sequence_bias``
into the checkpoint's generation config that makes greedy decoding spell exactly that answer (a
scripted model, still run through the real load/generate path).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from .checkpoint import init_step_checkpoint

#: Qwen2-VL's special tokens, in the order the tiny tokenizer assigns ids to them.
QWEN_SPECIAL_TOKENS = (
    "<|endoftext|>", "<|im_start|>", "<|im_end|>", "<|vision_start|>", "<|vision_end|>",
    "<|image_pad|>", "<|video_pad|>",
)

#: A Qwen-style chat template: string or list content, image placeholders, generation prompt.
QWEN_CHAT_TEMPLATE = (
    "{% for message in messages %}<|im_start|>{{ message['role'] }}\n"
    "{% if message['content'] is string %}{{ message['content'] }}{% else %}"
    "{% for part in message['content'] %}"
    "{% if part['type'] == 'image' %}<|vision_start|><|image_pad|><|vision_end|>"
    "{% elif part['type'] == 'text' %}{{ part['text'] }}{% endif %}"
    "{% endfor %}{% endif %}<|im_end|>\n{% endfor %}"
    "{% if add_generation_prompt %}<|im_start|>assistant\n{% endif %}"
)

_CORPUS = (
    "Thought: the Apple is on the CounterTop near Marker 3, so I walk there. Decision: Marker 3\n"
    "Decision: forward left right stop pickup put open close toggle_on toggle_off slice "
    "Fridge Microwave Sink Faucet DiningTable Instruction subgoal navigate Holding nothing "
    "Visible markers: 0, 1, 2, 4, 5, 6, 7, 8, 9. What is your next action?"
)


def build_tiny_qwen_vl(
    path: str | Path,
    seed: int = 0,
    vocab_size: int = 400,
    answer: str | None = None,
    text: dict | None = None,
    vision: dict | None = None,
) -> Path:
    """Write a random Qwen2.5-VL (2 layers, hidden 64) with tokenizer and processor to ``path``.

    With ``answer``, greedy decoding is biased to produce exactly ``answer`` then end. ``text`` and
    ``vision`` override the text and vision config entries (e.g. a ~100M-parameter model for
    throughput figures: :data:`CONFIG_100M`).
    """
    import torch
    from tokenizers import Tokenizer, decoders, models, pre_tokenizers, trainers
    from transformers import (
        PreTrainedTokenizerFast,
        Qwen2_5_VLConfig,
        Qwen2_5_VLForConditionalGeneration,
        Qwen2VLImageProcessorPil,
    )

    from .processor import ImageOnlyQwenVLProcessor

    out = Path(path)
    bpe = Tokenizer(models.BPE())
    bpe.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
    bpe.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(
        vocab_size=vocab_size,
        special_tokens=list(QWEN_SPECIAL_TOKENS),
        initial_alphabet=pre_tokenizers.ByteLevel.alphabet(),
        show_progress=False,
    )
    bpe.train_from_iterator([_CORPUS] * 4, trainer)
    tokenizer = PreTrainedTokenizerFast(
        tokenizer_object=bpe, eos_token="<|im_end|>", pad_token="<|endoftext|>"
    )
    tokenizer.chat_template = QWEN_CHAT_TEMPLATE
    ids = {t: tokenizer.convert_tokens_to_ids(t) for t in QWEN_SPECIAL_TOKENS}
    image_processor = Qwen2VLImageProcessorPil(min_pixels=28 * 28 * 4, max_pixels=28 * 28 * 64)
    processor = ImageOnlyQwenVLProcessor(image_processor, tokenizer, chat_template=QWEN_CHAT_TEMPLATE)
    config = Qwen2_5_VLConfig(
        text_config={
            "vocab_size": len(tokenizer),
            "hidden_size": 64,
            "intermediate_size": 128,
            "num_hidden_layers": 2,
            "num_attention_heads": 4,
            "num_key_value_heads": 2,
            "max_position_embeddings": 4096,
            "rope_parameters": {"rope_type": "default", "rope_theta": 10000.0, "mrope_section": [2, 3, 3]},
            "bos_token_id": ids["<|endoftext|>"],
            "eos_token_id": ids["<|im_end|>"],
            "pad_token_id": ids["<|endoftext|>"],
            **(text or {}),
        },
        vision_config={
            "depth": 2,
            "hidden_size": 32,
            "intermediate_size": 64,
            "num_heads": 2,
            "out_hidden_size": 64,
            "fullatt_block_indexes": [1],
            "window_size": 56,
            "patch_size": 14,
            "spatial_merge_size": 2,
            "temporal_patch_size": 2,
            **(vision or {}),
        },
        image_token_id=ids["<|image_pad|>"],
        video_token_id=ids["<|video_pad|>"],
        vision_start_token_id=ids["<|vision_start|>"],
        vision_end_token_id=ids["<|vision_end|>"],
    )
    torch.manual_seed(seed)
    model = Qwen2_5_VLForConditionalGeneration(config)
    model.generation_config.eos_token_id = ids["<|im_end|>"]
    model.generation_config.pad_token_id = ids["<|endoftext|>"]
    if answer is not None:
        model.generation_config.sequence_bias = _scripted_bias(tokenizer, answer, ids["<|im_end|>"])
    model.save_pretrained(out)
    processor.save_pretrained(out)
    return out


#: A ~100M-parameter configuration (14 layers of hidden 768; a 4-block vision tower) for
#: throughput figures on CPU: ``build_tiny_qwen_vl(path, text=CONFIG_100M["text"], vision=...)``.
CONFIG_100M: dict[str, dict] = {
    "text": {"hidden_size": 768, "intermediate_size": 2048, "num_hidden_layers": 14, "num_attention_heads": 12,
             "num_key_value_heads": 4,
             "rope_parameters": {"rope_type": "default", "rope_theta": 10000.0, "mrope_section": [8, 12, 12]}},
    "vision": {"depth": 4, "hidden_size": 256, "intermediate_size": 512, "num_heads": 4, "out_hidden_size": 768,
               "fullatt_block_indexes": [3]},
}


def _scripted_bias(tokenizer: object, answer: str, eos: int) -> list[list[object]]:
    """Sequence biases that make greedy decoding spell ``answer`` and stop.

    Every prefix of the answer's tokens gets a bias that grows with its length, so the longest
    prefix matching what was generated so far always decides the next token.
    """
    tokens = [*tokenizer.encode(answer, add_special_tokens=False), eos]  # type: ignore[attr-defined]
    return [[tokens[: i + 1], 50.0 + 10.0 * i] for i in range(len(tokens))]



def build_tiny_step(path: str | Path, seed: int = 0, answer: str | None = None) -> Path:
    """Write a tiny STEP checkpoint to ``path`` (``answer``: a scripted greedy answer, as in
    :func:`~build_tiny_qwen_vl`)."""
    with tempfile.TemporaryDirectory(prefix="tiny-qwen-") as base:
        build_tiny_qwen_vl(Path(base) / "base", seed=seed, answer=answer)
        return init_step_checkpoint(Path(base) / "base", Path(path))


def main(argv: list[str] | None = None) -> int:
    """``python -m step_plugins.step_model.tiny OUT_DIR``: write a tiny STEP checkpoint."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m step_plugins.step_model.tiny OUT_DIR", file=sys.stderr)
        return 2
    print(build_tiny_step(Path(args[0])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
