"""Build the viewer of a run folder and screenshot one decision in headless Chromium.

    python scripts/viewer_screenshot.py RUN_FOLDER [--episode ID] [--decision N] [--out docs/images/viewer.png]

Makes the picture in docs/viewer.md, e.g. from
``step-run recipes/full.yaml run.record=true run.episodes=4 run.out_dir=runs/recorded``.
Needs Debian's chromium (scripts/setup.sh); no selenium: the page opens at ``#<episode>/<decision>``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from urllib.parse import quote

from step_framework.viewer.cli import main as step_view

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_folder", type=Path)
    parser.add_argument("--episode", help="episode id (default: the first with recorded decisions)")
    parser.add_argument("--decision", type=int, default=0)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images" / "viewer.png")
    parser.add_argument("--size", default="1500,950", help="window width,height")
    args = parser.parse_args()
    if step_view([str(args.run_folder)]) != 0:
        return 2
    episode = args.episode
    if episode is None:
        for line in (args.run_folder / "results.jsonl").read_text().splitlines():
            candidate = json.loads(line)["episode_id"]
            if (args.run_folder / "episodes" / candidate / "decisions.jsonl").exists():
                episode = candidate
                break
    url = (args.run_folder / "viewer" / "index.html").resolve().as_uri()
    if episode:
        url += f"#{quote(episode, safe='')}/{args.decision}"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run(
        ["chromium", "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
         f"--window-size={args.size}", f"--screenshot={args.out.resolve()}", url],
        check=True, capture_output=True, timeout=120,
    )
    print(f"wrote {args.out} ({url})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
