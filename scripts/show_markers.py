"""Write the prompted view (numbered SoM markers on the egocentric image) to a PNG.

    .venv/bin/python scripts/show_markers.py [--env synthetic|sapien_room|sapien] [--out markers.png]
"""

from __future__ import annotations

import argparse

import cv2

from step_plugins.perception.demo import run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="synthetic", help="synthetic (analytic kitchen), sapien_room (the kitchen rendered by SAPIEN) or an environment name")
    parser.add_argument("--out", default="markers.png")
    args = parser.parse_args()
    result = run(args.env)
    cv2.imwrite(args.out, cv2.cvtColor(result.markers.image, cv2.COLOR_RGB2BGR))
    print(f"{args.out}: {len(result.markers.markers)} markers")


if __name__ == "__main__":
    main()
