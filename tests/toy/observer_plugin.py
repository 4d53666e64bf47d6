"""Test-only observer: records every life-cycle hook call into a JSON-lines file."""

from __future__ import annotations

import json
import os

from step_framework import hookimpl

def _write(event: str, **fields) -> None:
    """Append one event to ``$STEP_TEST_OBSERVER_LOG``; nothing when a test did not name a log."""
    log = os.environ.get("STEP_TEST_OBSERVER_LOG")
    if not log:
        return
    with open(log, "a", encoding="utf-8") as fh:
        fh.write(json.dumps({"event": event, "pid": os.getpid(), **fields}) + "\n")


@hookimpl
def step_run_start(run):
    _write("run_start", worker=run.worker)


@hookimpl
def step_episode_start(run, episode, observation):
    _write("episode_start", episode=episode.episode_id, step=observation.step)


@hookimpl
def step_after_decision(run, episode, planner_input, reply):
    _write("after_decision", episode=episode.episode_id, decision=reply.decision.describe(), step=planner_input.step)


@hookimpl
def step_after_action(run, episode, action, observation):
    _write("after_action", episode=episode.episode_id, action=action.name, ok=observation.last_action_success)


@hookimpl
def step_episode_end(run, episode, result):
    result.extra["observed"] = True
    _write("episode_end", episode=episode.episode_id, steps=result.steps)


@hookimpl
def step_run_end(run, metrics):
    _write("run_end", episodes=metrics["episodes"])


@hookimpl
def step_compute_metrics(results):
    return {"mean_path_m": sum(r.path_length_m for r in results) / len(results) if results else 0.0}
