"""Write the target room type of each ObjectNav episode of sapien split files, for ``step-report --rooms``.

    python scripts/objectnav_rooms.py ~/.cache/step/sapien_env/test_seen-*.jsonl > rooms.jsonl
    step-report results/protocol --rooms rooms.jsonl

An episode's split record (``EpisodeSpec.info``) holds the seeds of its layout and the instance ids
of its task (``info.task.subgoal_ids``) but not the rooms of the instances, so this rebuilds each
layout from its seeds (deterministic, about 0.3 s each) and looks the target up: ``target_room``
is the room type of the instance the ObjectNav subgoal names (the lowest-id instance of the
category); ``target_rooms`` lists the room types of every instance of the category (success is
reaching any of them). One JSON line per ObjectNav episode.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from step_plugins.sapien_env import layout as layout_mod


def rooms_of(spec: dict) -> dict:
    info = spec["info"]
    layout = layout_mod.generate(info["layout_seed"], info["n_rooms"], info["object_seed"])
    target = layout.instances[info["task"]["subgoal_ids"][0]]
    category = info["task"]["slots"]["obj"]
    if target.category != category:
        raise SystemExit(f"{spec['episode_id']}: rebuilt layout disagrees with the split file "
                         f"(instance {target.iid} is a {target.category}, the task names {category})")
    kinds = sorted({layout.rooms[i.room].kind for i in layout.instances.values() if i.category == category})
    return {"episode_id": spec["episode_id"], "target": category, "target_room": layout.rooms[target.room].kind,
            "target_rooms": kinds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("splits", nargs="+", type=Path, help="split files (EpisodeSpec JSON lines)")
    args = parser.parse_args()
    for path in args.splits:
        for line in path.read_text().splitlines():
            spec = json.loads(line)
            if spec.get("task_type") == "objectnav":
                sys.stdout.write(json.dumps(rooms_of(spec)) + "\n")


if __name__ == "__main__":
    main()
