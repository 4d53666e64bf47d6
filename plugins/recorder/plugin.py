"""The recorder: with ``run.record: true`` each episode folder gets one picture per decision
(prompted view | Annotated Semantic Map | reasoning and decision), the view and the map on their
own, ``decisions.jsonl`` (one line per decision, read by ``step-view``), ``episode.json`` and an
episode video.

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
    if not _recording(run):
        return
    import json

    from step_framework.run_folder import EPISODE_FILE, write_atomic

    from .decisions import episode_header

    stale = _OPEN.pop(episode.episode_id, None)  # left open by an episode that raised before its end
    if stale is not None:
        stale.close()
    folder = run.episode_dir(episode.episode_id)
    write_atomic(folder / EPISODE_FILE, json.dumps(episode_header(episode), indent=1) + "\n")


@hookimpl
def step_after_decision(run: Any, episode: Any, planner_input: Any, reply: Any) -> None:
    if not _recording(run):
        return
    from .recorder import EpisodeRecording

    recording = _OPEN.get(episode.episode_id)
    if recording is None:
        recording = _OPEN[episode.episode_id] = EpisodeRecording(run.episode_dir(episode.episode_id))
    recording.add_decision(planner_input, reply)


@hookimpl
def step_episode_end(run: Any, episode: Any, result: Any) -> None:
    if not _recording(run):
        return
    recording = _OPEN.pop(episode.episode_id, None)
    if recording is None:
        return
    video = recording.close()
    from step_framework.run_folder import DECISIONS_FILE

    result.extra["recording"] = {
        "frames": recording.frames,
        "video": video.name if video else None,
        "decisions": DECISIONS_FILE,
    }
