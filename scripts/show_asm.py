"""Write the Annotated Semantic Map (what the planner sees) to a PNG.

    .venv/bin/python scripts/show_asm.py [--env synthetic|sapien_room|sapien] [--out asm.png] [--no-heading-up]
"""

from __future__ import annotations

import argparse

import cv2

from step_plugins.perception.asm import AsmRenderer
from step_plugins.perception.demo import run
from step_plugins.perception.params import AsmParams


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="synthetic", help="synthetic (analytic kitchen), sapien_room (the kitchen rendered by SAPIEN) or an environment name")
    parser.add_argument("--out", default="asm.png")
    parser.add_argument("--no-heading-up", action="store_true", help="world +y up (the ablation)")
    args = parser.parse_args()
    result = run(args.env)
    renderer = AsmRenderer(AsmParams(heading_normalization=not args.no_heading_up))
    rendered = renderer.render(result.semantic_map, focus=result.focus)
    cv2.imwrite(args.out, cv2.cvtColor(rendered.image, cv2.COLOR_RGB2BGR))
    print(f"{args.out}: labels " + ", ".join(label.category for label in rendered.labels))


if __name__ == "__main__":
    main()
