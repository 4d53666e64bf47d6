"""Write the raw semantic map M_t (north up, a 12 m crop around the agent) to a PNG.

    .venv/bin/python scripts/show_map.py [--env synthetic|sapien_room|sapien] [--out map.png] [--scale 2]
"""

from __future__ import annotations

import argparse

import cv2

from step_plugins.perception.demo import raw_map_image, run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="synthetic", help="synthetic (analytic kitchen), sapien_room (the kitchen rendered by SAPIEN) or an environment name")
    parser.add_argument("--out", default="map.png")
    parser.add_argument("--scale", type=int, default=2, help="pixels per map cell")
    args = parser.parse_args()
    result = run(args.env)
    image = raw_map_image(result.semantic_map)
    image = cv2.resize(image, None, fx=args.scale, fy=args.scale, interpolation=cv2.INTER_NEAREST)
    cv2.imwrite(args.out, cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    m = result.semantic_map
    print(f"{args.out}: {int(m.obstacle.sum())} obstacle cells, {int(m.explored.sum())} explored")


if __name__ == "__main__":
    main()
