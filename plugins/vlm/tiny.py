"""Tiny random checkpoints with the real file layout, for tests and smoke runs without weights.

Each builder writes a folder that loads through exactly the code a real checkpoint takes
(``from_pretrained`` on a path): config, safetensors weights, tokenizer, image-processor
config and (for Qwen) a chat template. The models are random: their answers are noise, which
the parser turns into its fallback action — unless ``answer`` is given: the Qwen builder then
writes a ``sequence_bias`` into the checkpoint's generation config that makes greedy decoding
spell exactly that answer (a scripted model, still run through the real load/generate path).
``python -m step_plugins.vlm.tiny OUT_DIR`` writes all three (the Qwen one is
:func:`step_plugins.step_model.tiny.build_tiny_qwen_vl`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from step_plugins.step_model.tiny import build_tiny_qwen_vl

#: Words of the tiny GroundingDINO's BERT vocabulary (WordPiece, lower case).
GROUNDING_WORDS = (
    "[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]", ".", ",", "ground", "carpet", "apple", "fridge",
    "counter", "top", "table", "dining", "sink", "basin", "microwave", "mug", "bread", "knife",
    "lamp", "desk", "floor", "wall", "box", "sofa", "cabinet", "faucet", "potato", "egg", "a",
)


def build_tiny_grounding_dino(path: str | Path, seed: int = 0) -> Path:
    """Write a random GroundingDINO (Swin 16-d, BERT 32-d, 2 decoder layers) to ``path``."""
    import torch
    from transformers import (
        BertTokenizer,
        GroundingDinoConfig,
        GroundingDinoForObjectDetection,
        GroundingDinoImageProcessorPil,
        GroundingDinoProcessor,
    )

    out = Path(path)
    tokenizer = BertTokenizer(vocab={word: i for i, word in enumerate(GROUNDING_WORDS)})
    config = GroundingDinoConfig(
        backbone_config={
            "model_type": "swin", "embed_dim": 16, "depths": [1, 1, 1, 1], "num_heads": [1, 1, 1, 1],
            "window_size": 4, "image_size": 64, "out_indices": [2, 3, 4],
        },
        text_config={
            "model_type": "bert", "vocab_size": len(GROUNDING_WORDS), "hidden_size": 32,
            "num_hidden_layers": 1, "num_attention_heads": 2, "intermediate_size": 64,
            "max_position_embeddings": 64,
        },
        d_model=32, encoder_layers=1, decoder_layers=2, encoder_ffn_dim=64, decoder_ffn_dim=64,
        encoder_attention_heads=2, decoder_attention_heads=2, num_queries=20, max_text_len=48,
        encoder_n_points=2, decoder_n_points=2,
    )
    torch.manual_seed(seed)
    model = GroundingDinoForObjectDetection(config)
    processor = GroundingDinoProcessor(
        GroundingDinoImageProcessorPil(size={"shortest_edge": 96, "longest_edge": 128}), tokenizer
    )
    model.save_pretrained(out)
    processor.save_pretrained(out)
    return out


def build_tiny_sam(path: str | Path, seed: int = 0) -> Path:
    """Write a random SAM (ViT 32-d on 64 px inputs) with its processor to ``path``."""
    import torch
    from transformers import SamConfig, SamImageProcessorPil, SamModel, SamProcessor

    out = Path(path)
    config = SamConfig(
        vision_config={
            "hidden_size": 32, "output_channels": 16, "num_hidden_layers": 2, "num_attention_heads": 2,
            "image_size": 64, "patch_size": 16, "window_size": 2, "global_attn_indexes": [1],
            "mlp_dim": 64, "num_pos_feats": 8,
        },
        prompt_encoder_config={"hidden_size": 16, "image_size": 64, "patch_size": 16, "mask_input_channels": 4},
        mask_decoder_config={
            "hidden_size": 16, "mlp_dim": 32, "num_attention_heads": 2, "iou_head_hidden_dim": 16,
            "num_hidden_layers": 2,
        },
    )
    torch.manual_seed(seed)
    model = SamModel(config)
    processor = SamProcessor(
        SamImageProcessorPil(
            size={"longest_edge": 64}, pad_size={"height": 64, "width": 64},
            mask_size={"longest_edge": 16}, mask_pad_size={"height": 16, "width": 16},
        )
    )
    model.save_pretrained(out)
    processor.save_pretrained(out)
    return out


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m step_plugins.vlm.tiny OUT_DIR", file=sys.stderr)
        return 2
    root = Path(args[0])
    for name, build in (("qwen_vl", build_tiny_qwen_vl), ("grounding_dino", build_tiny_grounding_dino),
                        ("sam", build_tiny_sam)):
        print(build(root / name))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
