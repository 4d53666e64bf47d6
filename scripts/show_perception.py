"""Write the docs' example figure: the prompted view beside the Annotated Semantic Map.

    .venv/bin/python scripts/show_perception.py [--env sapien_room] [--out docs/images/perception_example.png]
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np

from step_plugins.perception.demo import raw_map_image, run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="sapien_room", help="synthetic, sapien_room or an environment name")
    parser.add_argument("--out", default="docs/images/perception_example.png")
    args = parser.parse_args()
    result = run(args.env)
    height = result.rendered.image.shape[0]
    view = result.markers.image
    view = cv2.resize(view, (view.shape[1] * height // view.shape[0], height), interpolation=cv2.INTER_AREA)
    raw = cv2.resize(raw_map_image(result.semantic_map, crop_m=8.0), (height, height), interpolation=cv2.INTER_NEAREST)
    gap = np.full((height, 6, 3), 255, dtype=np.uint8)
    figure = np.concatenate([view, gap, raw, gap, result.rendered.image], axis=1)
    figure = cv2.resize(figure, None, fx=0.8, fy=0.8, interpolation=cv2.INTER_AREA)
    cv2.imwrite(args.out, cv2.cvtColor(figure, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(f"{args.out}: {figure.shape[1]}x{figure.shape[0]}")


if __name__ == "__main__":
    main()
