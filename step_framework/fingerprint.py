"""A trajectory's fingerprint: one short hash of every decision and low-level action of an episode.

The episode loop feeds each planner decision and each action (with the pose and the success it
led to) into a :class:`TrajectoryFingerprint` and leaves the digest in
``EpisodeResult.extra["trajectory"]``. Two runs whose episodes have the same fingerprint made the
same decisions and the same moves, down to the interaction masks and the exact float poses; a
single different move changes it. Compare the fingerprints of two run folders' ``results.jsonl``
to check that a change kept every trajectory (``tests/test_fingerprint.py``).
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from .types import Action, Decision, Observation

#: Where the loop leaves the digest in ``EpisodeResult.extra``.
EXTRA_KEY = "trajectory"


class TrajectoryFingerprint:
    """A running hash (BLAKE2b, 16 bytes) of an episode's decisions and actions, in order."""

    def __init__(self) -> None:
        self._hash = hashlib.blake2b(digest_size=16)

    def decision(self, decision: Decision) -> None:
        """Add one planner decision (every field, as its record)."""
        self._add("d", json.dumps(decision.to_dict(), sort_keys=True, default=str))

    def action(self, action: Action, observation: Observation) -> None:
        """Add one low-level action and what came of it: the pose (exact floats) and the success."""
        pose = observation.pose
        mask = "" if action.mask is None else hashlib.blake2b(
            np.packbits(np.asarray(action.mask, dtype=bool)).tobytes() + repr(action.mask.shape).encode(),
            digest_size=8).hexdigest()
        self._add("a", f"{action.name}|{action.object_id}|{mask}|{pose.x!r}|{pose.y!r}|{pose.heading_deg!r}|"
                       f"{bool(observation.last_action_success)}")

    def _add(self, tag: str, text: str) -> None:
        self._hash.update(f"{tag}:{text}\n".encode())

    def hexdigest(self) -> str:
        """The digest so far (32 hex characters)."""
        return self._hash.hexdigest()
