"""One sample of each kind from a STEP-CoT dataset, as Markdown with its images copied beside it.

    .venv/bin/python scripts/show_stepcot.py data/stepcot docs/images/data > fragment.md

Kinds: Stream A by label (marker, base action, interaction, stop) and each Stream B type. The
first sample of each kind in the train shards is taken (the shards' order is fixed, so the
choice is reproducible).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from step_plugins.data.records import read_samples, strip_image_tags


def kind_of(sample) -> str:
    if sample.stream == "A":
        return f"A / {sample.label['kind']}"
    return f"B / {sample.type}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("dataset", type=Path)
    parser.add_argument("images_out", type=Path, help="folder the images are copied to")
    parser.add_argument("--relative-to", type=Path, default=Path("docs"), help="Markdown image links are relative to this")
    args = parser.parse_args(argv)
    args.images_out.mkdir(parents=True, exist_ok=True)
    chosen: dict[str, object] = {}
    for sample in read_samples(args.dataset, "train"):
        # a marker sample far enough into an episode that the map shows something
        if kind_of(sample) == "A / marker" and sample.step < 6:
            continue
        chosen.setdefault(kind_of(sample), sample)
    out = sys.stdout
    for kind in sorted(chosen):
        sample = chosen[kind]
        out.write(f"### {kind} — `{sample.id}`\n\n")
        links = []
        for image in sample.images:
            target = args.images_out / f"{sample.episode_id}-{Path(image).name}"
            shutil.copyfile(args.dataset / image, target)
            links.append(f"![{Path(image).stem}]({target.relative_to(args.relative_to).as_posix()})")
        if links:
            out.write(" ".join(links) + "\n\n")
        user, _ = strip_image_tags(sample.turn("user") or "")
        out.write("User:\n\n```text\n" + user.strip() + "\n```\n\nAssistant:\n\n```text\n"
                  + (sample.turn("assistant") or "").strip() + "\n```\n\n")
        if sample.label:
            out.write(f"Label: `{ {k: v for k, v in sample.label.items() if v is not None} }`\n\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
