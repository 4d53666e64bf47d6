"""A small synthetic STEP-CoT folder whose labels STEP-lite can learn: walk to the marker nearest
the target's label on the map (built in the canonical layout step-data writes, format
step-cot/2; :func:`as_step_cot_1` rewrites a sample as step-cot/1 wrote it)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

VIEW, MAP = (320, 240), (630, 480)  # (width, height) as step-data saves them


def _sample(rng: np.random.Generator, root: Path, episode: str, step: int) -> list[dict]:
    stem = f"images/{episode}/t{step:04d}-g00"
    (root / "images" / episode).mkdir(parents=True, exist_ok=True)
    Image.fromarray(rng.integers(0, 256, (VIEW[1], VIEW[0], 3), dtype=np.uint8)).save(root / f"{stem}-view.png")
    Image.fromarray(rng.integers(0, 256, (MAP[1], MAP[0], 3), dtype=np.uint8)).save(root / f"{stem}-map.png")
    ids = list(range(1, 7))
    view_markers = {str(i): [float(rng.uniform(10, 310)), float(rng.uniform(120, 230))] for i in ids}
    map_markers = {str(i): [float(rng.uniform(100, 380)), float(rng.uniform(100, 380))] for i in ids}
    target = [float(rng.uniform(40, 440)), float(rng.uniform(40, 440))]
    nearest = min(ids, key=lambda i: np.hypot(*(np.subtract(map_markers[str(i)], target))))
    points = {"view_size": list(VIEW), "map_size": list(MAP), "view_markers": view_markers, "map_markers": map_markers,
              "map_labels": [["Bowl", *target], ["Sink", 240.0, 100.0]], "map_agent": [239.5, 239.5]}
    key = f"{episode}/t{step:04d}/g00"
    plan = [{"action": "navigate", "target": "Bowl", "receptacle": None, "text": "Go to the bowl."}]
    if int(episode.rsplit("-", 1)[1]) % 2:  # odd episodes go on to pick the bowl up and put it in the sink
        plan += [{"action": "pickup", "target": "Bowl", "receptacle": None, "text": "Take the bowl."},
                 {"action": "put", "target": "Bowl", "receptacle": "Sink", "text": "Put it in the sink."}]
    meta = {"pose": [0.0, 0.0, 0.0], "subgoal_spec": {"action": "navigate", "target": "Bowl", "receptacle": None},
            "history": [{"kind": "base_action", "marker_id": None, "action": "RotateRight", "target": None,
                         "target_id": None, "target_pixel": None}] * (step % 3),
            "holding": None, "points": points, "where": {"Bowl": [target]},
            "failure": None if step % 4 else "blocked", "subgoals_left": len(plan) - 1,
            "facts": {"target": "Bowl", "in_view": False, "on_map": True, "known": True, "sector": "front",
                      "distance_m": 1.0, "map_direction": "up"}}
    base = {"episode_id": episode, "scene_id": "layout-0", "task_type": "objectnav", "step": step, "subgoal_index": 0}
    a = {"id": f"{key}/action", "stream": "A", "type": "action", **base,
         "images": [f"{stem}-view.png", f"{stem}-map.png"],
         "messages": [{"role": "user", "content": "<image>\n<image>\nWhat next?"},
                      {"role": "assistant", "content": f"Decision: Marker {nearest}"}],
         "label": {"kind": "marker", "marker_id": nearest, "action": None, "target": None, "target_id": None,
                   "target_pixel": None}, "meta": meta, "image_roles": ["view", "map"]}
    b = {"id": f"{key}/direction/0", "stream": "B", "type": "direction", **base, "images": [f"{stem}-map.png"],
         "messages": [{"role": "user", "content": "<image>\nWhere is the Sink?"}, {"role": "assistant", "content": "front"}],
         "label": None, "meta": {"truth": {"category": "Sink", "sector": "front"}}, "image_roles": ["map"]}
    if step < 7:  # the breakdown sample comes with the episode's last keyframe
        return [a, b]
    plan_text = "\n".join(f"{i + 1}. {g['action']} {g['target']}" for i, g in enumerate(plan))
    breakdown = {"id": f"{key}/breakdown/0", "stream": "B", "type": "breakdown", **base, "images": [],
                 "messages": [{"role": "user", "content": "Break the task down."},
                              {"role": "assistant", "content": plan_text}],
                 "label": None, "meta": {"truth": {"subgoals": plan}}, "image_roles": []}
    return [a, b, breakdown]


def as_step_cot_1(sample: dict) -> dict:
    """``sample`` as step-cot/1 wrote it: no image roles, the history as ``describe()`` text."""
    from step_framework.types import Decision

    old = {k: v for k, v in sample.items() if k != "image_roles"}
    if "history" in sample["meta"]:
        old["meta"] = {**sample["meta"], "history": [Decision.from_dict(d).describe() for d in sample["meta"]["history"]]}
    return old


def rewritten(source: Path, target: Path, change: Callable[[dict], dict]) -> Path:
    """A copy of the dataset ``source`` whose every sample went through ``change`` (images shared)."""
    (target / "data").mkdir(parents=True)
    (target / "images").symlink_to(source / "images")
    for shard in sorted((source / "data").glob("*.jsonl")):
        lines = [json.dumps(change(json.loads(line))) for line in shard.read_text().splitlines() if line]
        (target / "data" / shard.name).write_text("\n".join(lines) + "\n")
    return target


def _interaction(action: str, target: str) -> dict:
    return {"kind": "interaction", "marker_id": None, "action": action, "target": target, "target_id": None,
            "target_pixel": None}


#: What :func:`with_containers` makes of each step's label (the rest stay markers): the search
#: teacher opens the Fridge and closes it while the subgoal is ``navigate Bowl``, picks up a Cup
#: (a foreign interaction that no choice carries out), and at step 6 the subgoal is ``pickup Bowl``
#: with its own interaction.
CONTAINER_STEPS: dict[int, tuple[str, str]] = {2: ("OpenObject", "Fridge"), 5: ("CloseObject", "Fridge"),
                                               3: ("PickupObject", "Cup"), 6: ("PickupObject", "Bowl")}


def with_containers(sample: dict) -> dict:
    """A :func:`lite_dataset` sample whose label :data:`CONTAINER_STEPS` changes."""
    if sample["stream"] == "A" and sample["step"] in CONTAINER_STEPS:
        sample["label"] = _interaction(*CONTAINER_STEPS[sample["step"]])
        if sample["step"] == 6:
            sample["meta"]["subgoal_spec"] = {"action": "pickup", "target": "Bowl", "receptacle": None}
    return sample


@pytest.fixture(scope="session")
def lite_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("lite") / "stepcot"
    (root / "data").mkdir(parents=True)
    rng = np.random.default_rng(0)
    for part, episodes in (("train", range(8)), ("heldout", range(8, 10))):
        lines = [json.dumps(s) for e in episodes for t in range(8) for s in _sample(rng, root, f"ep-{e}", t)]
        (root / "data" / f"{part}-00000-of-00001.jsonl").write_text("\n".join(lines) + "\n")
    return root


@pytest.fixture(scope="session")
def containers_dataset(lite_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """:func:`lite_dataset` with the search teacher's container labels (:func:`with_containers`)."""
    return rewritten(lite_dataset, tmp_path_factory.mktemp("containers") / "stepcot", with_containers)


def _train_tiny(recipe: str, dataset: Path, folder: Path, *overrides: str) -> Path:
    """The weights of a tiny STEP-lite (16 channels, 32 wide) trained one epoch with
    ``recipes/train/<recipe>.yaml`` on ``dataset``, in ``folder``."""
    from step_plugins.learning import train_cli

    out = folder / "run"
    path = Path(__file__).resolve().parents[3] / "recipes" / "train" / f"{recipe}.yaml"
    code = train_cli.main([str(path), f"data.dataset={dataset}", f"out_dir={out}", "epochs=1", "model.width=16",
                           "model.hidden=32", "export=null", *overrides, "-q"])  # never over the shipped file
    assert code == 0
    return out / "model.safetensors"


@pytest.fixture(scope="session")
def lite_weights(lite_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Weights of a tiny STEP-lite trained one epoch on :func:`lite_dataset`."""
    return _train_tiny("step-lite", lite_dataset, tmp_path_factory.mktemp("lite_weights"))


@pytest.fixture(scope="session")
def lite_containers_weights(containers_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Weights of a tiny STEP-lite that opens and closes containers (recipes/train/step-lite-containers.yaml), one epoch."""
    return _train_tiny("step-lite-containers", containers_dataset, tmp_path_factory.mktemp("lite_containers_weights"))


@pytest.fixture(scope="session")
def lite_search_weights(lite_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Weights of a tiny STEP-lite with every optional part (recipes/train/step-lite-search.yaml), one epoch."""
    return _train_tiny("step-lite-search", lite_dataset, tmp_path_factory.mktemp("lite_search_weights"))


#: What :func:`with_walks` makes of each step's label besides :data:`CONTAINER_STEPS`: the search
#: teacher walks to the CounterTop (a usual place, not a subgoal's category) and to the Sink.
WALK_STEPS: dict[int, str] = {1: "CounterTop", 4: "Sink"}


def with_walks(sample: dict) -> dict:
    """A :func:`with_containers` sample whose label :data:`WALK_STEPS` changes to a navigate."""
    sample = with_containers(sample)
    if sample["stream"] == "A" and sample["step"] in WALK_STEPS:
        sample["label"] = {"kind": "navigate", "marker_id": None, "action": None, "target": WALK_STEPS[sample["step"]],
                           "target_id": None, "target_pixel": None}
    return sample


@pytest.fixture(scope="session")
def navigate_dataset(lite_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """:func:`lite_dataset` with container labels and the search teacher's walks (:func:`with_walks`)."""
    return rewritten(lite_dataset, tmp_path_factory.mktemp("walks") / "stepcot", with_walks)


@pytest.fixture(scope="session")
def lite_navigate_weights(navigate_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Weights of a tiny STEP-lite with the navigate choice (recipes/train/step-lite-navigate.yaml), one epoch."""
    return _train_tiny("step-lite-navigate", navigate_dataset, tmp_path_factory.mktemp("lite_navigate_weights"))


def with_sight(sample: dict) -> dict:
    """A :func:`lite_dataset` sample whose subgoal picks the bowl up, with the bowl in view
    (``meta.sight``) at a range drawn from the sample's id: its label is the pickup within reach
    and the marker beyond. Nothing else the network reads tells the two apart."""
    import zlib

    from step_plugins.data.sight import REACH_M, ObjectSight, Sight

    if sample["stream"] != "A":
        return sample
    range_m = 0.5 + 2.5 * (zlib.crc32(sample["id"].encode()) % 1000) / 1000
    bowl = ObjectSight(pixels=300, range_m=round(range_m, 3), distance_m=round(0.9 * range_m, 3), bearing_deg=0.0,
                       u=0.5, v=0.6)
    sample["meta"]["sight"] = Sight({"Bowl": bowl}, clear_ahead_m=2.0).to_dict()
    sample["meta"]["subgoal_spec"] = {"action": "pickup", "target": "Bowl", "receptacle": None}
    if range_m <= REACH_M:
        sample["label"] = _interaction("PickupObject", "Bowl")
    return sample


@pytest.fixture(scope="session")
def sight_dataset(lite_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """:func:`lite_dataset` with ``meta.sight`` and pickups within reach (:func:`with_sight`)."""
    return rewritten(lite_dataset, tmp_path_factory.mktemp("sight") / "stepcot", with_sight)


@pytest.fixture(scope="session")
def lite_sight_weights(sight_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Weights of a tiny STEP-lite that reads ``sight``, one epoch."""
    return _train_tiny("step-lite", sight_dataset, tmp_path_factory.mktemp("lite_sight_weights"), "model.sight=true")
