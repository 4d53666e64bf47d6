"""Write a contact sheet of the sapien environment: expert views along an episode + the top-down map.

Each row is one episode (its instruction on top): frames sampled along the expert's trajectory,
the instance segmentation of the last one, and the ground-truth top-down map with the path.

    .venv/bin/python scripts/show_sapien_env.py [--split valid_unseen] [--episodes 0 1 2] [--out sapien_env.png]
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np

from step_plugins.sapien_env.environment import SapienEnvironment
from step_plugins.sapien_env.params import SapienEnvParams
from step_plugins.sapien_env.topdown import category_color, render

FRAMES = 5


def _ids_image(ids: np.ndarray, categories: dict[int, str]) -> np.ndarray:
    out = np.zeros((*ids.shape, 3), dtype=np.uint8)
    for iid in np.unique(ids):
        if iid:
            out[ids == iid] = category_color(categories[int(iid)])
    return out


def episode_row(env: SapienEnvironment, index: int) -> np.ndarray:
    episode = env.episodes()[index]
    obs = env.reset(episode)
    frames, path = [obs.rgb], [(obs.pose.x, obs.pose.y)]
    while (action := env.expert_next_action()) is not None:
        obs = env.step(action)
        frames.append(obs.rgb)
        path.append((obs.pose.x, obs.pose.y))
    picks = [frames[int(i)] for i in np.linspace(0, len(frames) - 1, FRAMES)]
    h, w = picks[0].shape[:2]
    top = render(env.sim.layout, 30, agent=(obs.pose.x, obs.pose.y, obs.pose.heading_deg), path=path)
    top = cv2.resize(top, (int(top.shape[1] * h / top.shape[0]), h))
    row = np.concatenate([*picks, _ids_image(obs.instance_ids, obs.instance_categories), top], axis=1)
    banner = np.full((22, row.shape[1], 3), 255, dtype=np.uint8)
    status = env.goal_status(stopped=True)  # the expert stops when it is done
    text = f"{episode.episode_id} {episode.task_type}: {episode.instruction}  (L*={episode.expert_length}, GC {status.conditions_met}/{status.conditions_total})"
    cv2.putText(banner, text, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([banner, row], axis=0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", default="valid_unseen")
    parser.add_argument("--episodes", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--out", default="sapien_env.png")
    args = parser.parse_args()
    env = SapienEnvironment(SapienEnvParams(split=args.split, episodes=max(args.episodes) + 1))
    rows = [episode_row(env, i) for i in args.episodes]
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0)), constant_values=255) for r in rows]
    cv2.imwrite(args.out, cv2.cvtColor(np.concatenate(rows, axis=0), cv2.COLOR_RGB2BGR))
    env.close()
    print(f"{args.out}: {len(rows)} episodes")


if __name__ == "__main__":
    main()
