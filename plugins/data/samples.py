"""From labelled keyframes to canonical samples: prompt, images, teacher, dual-stage validation.

Stream A: the user turn is the ``qwen_vl`` planner's own prompt for the keyframe's planner
input (:func:`step_plugins.vlm.prompts.build_prompt` with the recipe's ``data.prompt``
switches), the assistant turn the teacher's text. A sample is kept only if (eq. 10)

1. **consistency** — the planner's reading of the text
   (:func:`step_plugins.vlm.planner.read_answer`) is the label, and
2. the **judge** (when the recipe has one) passes it.

Rejections are counted by reason: ``parse_failed`` (the parser found no answer),
``consistency`` (it found another one), ``judge/<reason>``. Stream B samples come from the
skill generators and reuse the keyframe's images.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from step_framework.disk import write_png
from step_framework.run_folder import write_atomic
from step_framework.types import Decision, EpisodeSpec, record_to_dict
from step_framework.vocabulary import Vocabulary
from step_plugins.vlm.planner import read_answer
from step_plugins.vlm.pointing import image_size, prompt_points
from step_plugins.vlm.prompts import Prompt, build_prompt, describe_subgoal, downscale

from .components import SkillGenerator
from .keyframe import ImageRefs, Keyframe
from .params import DataConfig
from .teachers import thought_facts
from .visits import visits_at
from .where import where_target
from .records import IMAGES_DIR, MAP, NORTH_MAP, SAMPLES_FILE, STREAM_A_TYPE, VIEW, Sample, user_content

#: Lossless, and the same pixels give the same bytes. No row filter and zlib level 3: on the data
#: engine's views and maps about 3x faster to encode than libpng's adaptive filter choice, and
#: the files about 14 % smaller (docs/results.md, issue 23).
PNG_FLAGS = (cv2.IMWRITE_PNG_COMPRESSION, 3, cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_NONE)


def same_decision(a: Decision, b: Decision) -> bool:
    """Whether two decisions give the same answer (ids and pixels aside)."""
    return (a.kind, a.marker_id, a.action, a.target) == (b.kind, b.marker_id, b.action, b.target)


def save_png(path: Path, image: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_png(path, cv2.cvtColor(np.ascontiguousarray(image[..., :3]), cv2.COLOR_RGB2BGR), PNG_FLAGS)


class SampleMaker:
    """Makes and checks one episode's samples and saves their images under ``dataset_dir``."""

    def __init__(self, config: DataConfig, vocabulary: Vocabulary, dataset_dir: Path) -> None:
        self.config = config
        self.vocabulary = vocabulary
        self.dataset_dir = Path(dataset_dir)

    def prompt(self, keyframe: Keyframe) -> Prompt:
        """The planner's prompt at this keyframe (exactly what ``qwen_vl`` would send)."""
        return build_prompt(keyframe.planner_input, self.config.prompt)

    def save_images(self, keyframe: Keyframe, prompt: Prompt) -> ImageRefs:
        stem = f"{IMAGES_DIR}/{keyframe.episode.episode_id}/t{keyframe.step:04d}-g{keyframe.subgoal_index:02d}"
        refs: dict[str, str | None] = {"view": None, "map": None, "north_map": None}
        for name, image in (("view", prompt.view_image), ("map", prompt.map_image)):
            if image is not None:
                refs[name] = f"{stem}-{name}.png"
                save_png(self.dataset_dir / refs[name], image)
        if keyframe.north_map is not None:
            refs["north_map"] = f"{stem}-north.png"
            save_png(self.dataset_dir / refs["north_map"], downscale(keyframe.north_map.image, self.config.prompt.max_image_side))
        return ImageRefs(**refs)

    def _base(self, keyframe: Keyframe, stream: str, kind: str, sample_id: str) -> dict[str, Any]:
        e = keyframe.episode
        return dict(id=sample_id, stream=stream, type=kind, episode_id=keyframe.trajectory_id, scene_id=e.scene_id,
                    task_type=e.task_type, step=keyframe.step, subgoal_index=keyframe.subgoal_index)

    def stream_a(
        self, keyframe: Keyframe, prompt: Prompt, teacher: Any, teacher_name: str, judge: Any
    ) -> tuple[Sample | None, str | None]:
        """The Stream A sample of a keyframe, or (None, rejection reason)."""
        label = keyframe.label
        assert label is not None, "keyframes are labelled before samples are made"
        written = teacher.write(keyframe, label, prompt)
        walks = self.config.onpolicy is not None and self.config.onpolicy.label_navigate
        reply = read_answer(written.text, keyframe.planner_input, prompt, allow_navigate=walks)
        if reply.parse_failed:
            return None, "parse_failed"
        if not same_decision(reply.decision, label):
            return None, "consistency"
        if judge is not None:
            verdict = judge.judge(keyframe, label, written.text, prompt)
            if not verdict.passed:
                return None, f"judge/{verdict.reason}"
        system, user = prompt.messages[0], prompt.messages[1]
        user_text = next(p["text"] for p in user["content"] if p["type"] == "text")
        shown = [(r, role) for r, role in ((keyframe.images.view, VIEW), (keyframe.images.map, MAP)) if r]
        subgoal = keyframe.subgoal
        meta = {
            "teacher": teacher_name,
            "lookahead": keyframe.lookahead,
            "pose": [round(keyframe.truth.pose.x, 4), round(keyframe.truth.pose.y, 4), round(keyframe.truth.pose.heading_deg, 2)],
            "subgoal": describe_subgoal(subgoal) if subgoal else None,
            "subgoal_spec": None if subgoal is None else {
                "action": subgoal.action, "target": subgoal.target, "receptacle": subgoal.receptacle},
            "history": [record_to_dict(d) for d in keyframe.planner_input.history],
            "holding": keyframe.planner_input.observation.held_object,
            "facts": thought_facts(keyframe)[0].to_dict(),
            "points": prompt_points(keyframe.planner_input, prompt.view_image, prompt.map_image).to_dict(),
            "where": where_target(keyframe, image_size(prompt.map_image)),
            "failure": None if keyframe.planner_input.failure is None else keyframe.planner_input.failure.value,
            "subgoals_left": keyframe.planner_input.subgoals_left,
            **keyframe.meta,
        }
        if keyframe.history_outcomes is not None:
            meta["history_outcomes"] = list(keyframe.history_outcomes)
        if keyframe.visited is not None:
            meta["visits"] = visits_at(keyframe.planner_input, keyframe.visited).to_dict()
        if keyframe.sight is not None:
            meta["sight"] = keyframe.sight.to_dict()
        messages = [
            {"role": "system", "content": system["content"][0]["text"]},
            {"role": "user", "content": user_content(user_text, len(shown))},
            {"role": "assistant", "content": written.text},
        ]
        sample = Sample(**self._base(keyframe, "A", STREAM_A_TYPE, f"{keyframe.key()}/{STREAM_A_TYPE}"),
                        images=[r for r, _ in shown], messages=messages, label=record_to_dict(label), meta=meta,
                        image_roles=[role for _, role in shown])
        return sample, None

    def stream_b(self, keyframe: Keyframe, skills: Sequence[tuple[str, SkillGenerator]]) -> list[Sample]:
        out = []
        refs = {VIEW: keyframe.images.view, MAP: keyframe.images.map, NORTH_MAP: keyframe.images.north_map}
        for name, generator in skills:
            for i, skill in enumerate(generator.generate(keyframe)):
                images = [refs[k] for k in skill.images]
                if any(ref is None for ref in images):
                    continue  # the recipe does not make that image (no map renderer, no markers)
                messages = [
                    {"role": "user", "content": user_content(skill.question, len(images))},
                    {"role": "assistant", "content": skill.answer},
                ]
                out.append(Sample(**self._base(keyframe, "B", skill.skill, f"{keyframe.key()}/{name}/{i}"),
                                  images=images, messages=messages, label=None, meta={"truth": skill.truth},
                                  image_roles=list(skill.images)))
        return out


def write_episode(
    maker: SampleMaker,
    episode: EpisodeSpec,
    keyframes: Sequence[Keyframe],
    teacher: Any,
    judge: Any,
    skills: Sequence[tuple[str, SkillGenerator]],
) -> dict[str, Any]:
    """Make, check and write an episode's samples (one atomic file); returns its counts."""
    candidates: Counter[str] = Counter()
    kept: Counter[str] = Counter()
    rejections: Counter[str] = Counter()
    labels: Counter[str] = Counter()
    lines: list[str] = []
    teacher_name = maker.config.teacher.type
    for keyframe in keyframes:
        prompt = maker.prompt(keyframe)
        keyframe.images = maker.save_images(keyframe, prompt)
        candidates[f"A/{STREAM_A_TYPE}"] += 1
        sample, reason = maker.stream_a(keyframe, prompt, teacher, teacher_name, judge)
        if sample is None:
            rejections[str(reason)] += 1
        else:
            kept[f"A/{STREAM_A_TYPE}"] += 1
            labels[str(keyframe.label.kind)] += 1  # type: ignore[union-attr]
            lines.append(sample.to_json())
        for b in maker.stream_b(keyframe, skills):
            candidates[f"B/{b.type}"] += 1
            kept[f"B/{b.type}"] += 1
            lines.append(b.to_json())
    folder = maker.dataset_dir / "episodes" / episode.episode_id
    folder.mkdir(parents=True, exist_ok=True)
    write_atomic(folder / SAMPLES_FILE, "".join(line + "\n" for line in lines))
    return {
        "keyframes": len(keyframes),
        "candidates": dict(sorted(candidates.items())),
        "kept": dict(sorted(kept.items())),
        "rejections": dict(sorted(rejections.items())),
        "labels": dict(sorted(labels.items())),
    }
