"""The STEP model's architecture: a block diagram (PNG) and the freeze table with parameter counts.

    .venv/bin/python scripts/show_step_model.py docs/images/step_model.png

Parameter counts come from building the model on PyTorch's meta device (no weights, no memory)
with Qwen2.5-VL-7B-Instruct's published dimensions, and with the tiny test configuration; the
table prints as Markdown. The freeze column is the paper's default policy (both encoders frozen;
the LLM, both projectors and the boundary tokens trained).
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

from step_plugins.step_model.model import StepQwenVLConfig, StepQwenVLForConditionalGeneration, model_parts

#: Qwen2.5-VL-7B-Instruct's dimensions (its config.json on the hub).
QWEN25_VL_7B = {
    "hidden_size": 3584, "intermediate_size": 18944, "num_hidden_layers": 28, "num_attention_heads": 28,
    "num_key_value_heads": 4, "vocab_size": 152064, "tie_word_embeddings": False,
    "vision_config": {"depth": 32, "hidden_size": 1280, "intermediate_size": 3420, "num_heads": 16,
                      "out_hidden_size": 3584, "patch_size": 14, "spatial_merge_size": 2, "temporal_patch_size": 2,
                      "window_size": 112, "fullatt_block_indexes": [7, 15, 23, 31]},
}
#: The paper's default: encoders frozen, everything else trained.
TRAINED = {"view_encoder": False, "view_projector": True, "map_encoder": False, "map_projector": True,
           "boundary": True, "llm": True}


def counts(config: StepQwenVLConfig) -> dict[str, int]:
    with torch.device("meta"):
        model = StepQwenVLForConditionalGeneration(config)
    return {part: sum(p.numel() for _, p in params) for part, params in model_parts(model).items()}


def table(rows: dict[str, int]) -> str:
    total = sum(rows.values())
    trained = sum(n for part, n in rows.items() if TRAINED[part])
    lines = ["| part | default | parameters | share |", "|---|---|---:|---:|"]
    for part, n in rows.items():
        lines.append(f"| `{part}` | {'trained' if TRAINED[part] else 'frozen'} | {n:,} | {100 * n / total:.1f} % |")
    lines.append(f"| **total** | {trained:,} trained | {total:,} | |")
    return "\n".join(lines)


def diagram(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyBboxPatch

    fig, ax = plt.subplots(figsize=(10, 4.2), dpi=110)
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 4.2)
    ax.axis("off")

    def box(x: float, y: float, w: float, h: float, text: str, colour: str) -> None:
        ax.add_patch(FancyBboxPatch((x, y), w, h, boxstyle="round,pad=0.04", fc=colour, ec="#333333"))
        ax.text(x + w / 2, y + h / 2, text, ha="center", va="center", fontsize=8.5)

    def arrow(x0: float, y0: float, x1: float, y1: float) -> None:
        ax.annotate("", (x1, y1), (x0, y0), arrowprops={"arrowstyle": "->", "color": "#333333"})

    frozen, trained, data = "#d9d9d9", "#b7e1cd", "#fce8b2"
    box(0.1, 3.2, 1.6, 0.6, "instruction +\nsubgoal text", data)
    box(0.1, 1.9, 1.6, 0.6, "Annotated\nSemantic Map", data)
    box(0.1, 0.6, 1.6, 0.6, "prompted view\n(markers)", data)
    box(2.2, 3.2, 1.7, 0.6, "token embeddings", trained)
    box(2.2, 1.9, 1.7, 0.6, "map encoder\n(copy of the ViT)", frozen)
    box(2.2, 0.6, 1.7, 0.6, "vision encoder\n(ViT)", frozen)
    box(4.3, 1.9, 1.4, 0.6, "map projector\n(merger copy)", trained)
    box(4.3, 0.6, 1.4, 0.6, "view projector\n(merger)", trained)
    for y in (3.5, 2.2, 0.9):
        arrow(1.7, y, 2.2, y)
    arrow(3.9, 2.2, 4.3, 2.2)
    arrow(3.9, 0.9, 4.3, 0.9)
    box(6.1, 0.5, 1.5, 3.4, "H_t =\n[s_inst; X_inst;\n s_map; Z_map;\n s_view; Z_vis]\n\nboundary tokens\ns_inst, s_map, s_view\n(learned)", trained)
    arrow(3.9, 3.5, 6.1, 3.5)
    arrow(5.7, 2.2, 6.1, 2.2)
    arrow(5.7, 0.9, 6.1, 0.9)
    box(8.0, 1.6, 1.8, 1.2, "Qwen2.5 LLM\n→ chain of thought\n→ Decision:\nmarker / action / stop", trained)
    arrow(7.6, 2.2, 8.0, 2.2)
    ax.text(0.1, 0.1, "grey: frozen (default)   green: trained   yellow: inputs", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else Path("docs/images/step_model.png")
    out.parent.mkdir(parents=True, exist_ok=True)
    diagram(out)
    print(f"diagram: {out}\n\nSTEP on Qwen2.5-VL-7B (meta device):\n")
    print(table(counts(StepQwenVLConfig(**QWEN25_VL_7B))))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
