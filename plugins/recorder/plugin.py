"""The recorder: with ``run.record: true`` each episode folder gets one picture per decision
(prompted view | Annotated Semantic Map | reasoning and decision) and an episode video.

Off by default; when off every hook returns after one attribute check (OpenCV is imported only
when recording).
"""

from __future__ import annotations

from typing import Any

from step_framework import hookimpl
from step_framework.registry import StageRegistry

#: Open recordings of this process, by episode id.
_OPEN: dict[str, Any] = {}


def _recording(run: Any) -> bool:
    return bool(getattr(getattr(getattr(run, "recipe", None), "run", None), "record", False))


@hookimpl
def step_register_stages(registry: StageRegistry) -> None:
    """The recorder is an observer plugin: it registers no stage."""


@hookimpl
def step_episode_start(run: Any, episode: Any, observation: Any) -> None:
    if _recording(run):
        _OPEN.pop(episode.episode_id, None)


@hookimpl
def step_after_decision(run: Any, episode: Any, planner_input: Any, reply: Any) -> None:
    if not _recording(run):
        return
    from .recorder import EpisodeRecording, compose

    recording = _OPEN.get(episode.episode_id)
    if recording is None:
        recording = _OPEN[episode.episode_id] = EpisodeRecording(run.episode_dir(episode.episode_id))
    recording.add(compose(planner_input, reply, recording.frames))


@hookimpl
def step_episode_end(run: Any, episode: Any, result: Any) -> None:
    if not _recording(run):
        return
    recording = _OPEN.pop(episode.episode_id, None)
    if recording is None:
        return
    video = recording.close()
    result.extra["recording"] = {"frames": recording.frames, "video": video.name if video else None}
