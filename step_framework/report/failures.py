"""Failure modes of failed episodes (the paper's Fig. 5), from documented rules over the record.

Each failed episode gets exactly one mode: the first rule, in this order, that holds. The
fields are those of :class:`~step_framework.types.EpisodeResult`; ``failures`` (the count of
each :class:`~step_framework.types.FailureCode`), ``subgoal_index`` and ``subgoals`` are the
entries the episode loop leaves in ``result.extra`` (runs recorded before the loop wrote them
lack them, and the rules that need them give ``unknown`` instead of guessing).

=== ================================================================ ==========================
 #   rule (over a failed episode's record)                             mode
=== ================================================================ ==========================
 1   ``error`` is set (the episode raised)                             error
 2   it ended on ``stop``/``subgoals_done`` after many failures (at    the largest failure
     least :data:`MIN_FAILURES`, and on :data:`FAILURE_SHARE` of its   group's mode (rules 7–9)
     planner calls or more): the planner gave its subgoals up
 3   it ended on ``stop``/``subgoals_done`` (every subgoal ended) and  object search failure
     is a navigation episode (``shortest_path_m`` set: it stopped
     where the target is not in reach and view)
 4   it ended on ``stop``/``subgoals_done`` otherwise: the subgoals    instruction misalignment
     were carried out but the goal is not met, so they did not
     match the instruction or the scene
 5   no ``failures`` count in the record (an older run) and it ran     step limit reached
     out of steps or decisions (``max_steps``/``max_decisions``)
 6   no ``failures`` count in the record (any other stop)              unknown
 7   the most frequent failure group is *segmentation*: ``no_target``  segmentation failure
     (the mask named no valid instance), counted only when the run's
     segmentation was not the exact oracle (``segmentation`` in its
     oracle settings)
 8   the most frequent failure group is *interaction*: the target not  interaction failure
     visible, out of reach, not interactable, hands full, closed,
     no room … (see :data:`INTERACTION_CODES`)
 9   the most frequent failure group is *navigation*: blocked,         navigation failure (stuck)
     unreachable, goal not reached, marker not in view, pitch limit
10   no failure at all and it ran out of steps or decisions: it        object search failure
     never found what the current subgoal needed
11   anything else (e.g. ``max_failed_actions`` with an empty count)   unknown
=== ================================================================ ==========================

Ties between groups go to the group listed first (segmentation, interaction, navigation).
``no_target`` under exact oracle segmentation counts as an interaction failure.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from typing import Any

from ..types import EpisodeResult, FailureCode

ERROR = "error"
SEGMENTATION = "segmentation failure"
MISALIGNMENT = "instruction misalignment"
SEARCH = "object search failure"
INTERACTION = "interaction failure"
NAVIGATION = "navigation failure (stuck)"
LIMIT = "step limit reached"
UNKNOWN = "unknown"

#: Every mode, in the order charts and tables show them.
MODES: tuple[str, ...] = (SEGMENTATION, MISALIGNMENT, SEARCH, INTERACTION, NAVIGATION, LIMIT, ERROR, UNKNOWN)

SEGMENTATION_CODES = frozenset({FailureCode.NO_TARGET.value})
NAVIGATION_CODES = frozenset(c.value for c in (
    FailureCode.BLOCKED, FailureCode.UNREACHABLE, FailureCode.NOT_REACHED, FailureCode.MARKER_NOT_IN_VIEW,
    FailureCode.PITCH_LIMIT,
))
#: Every other code is an interaction's failure (the simulator's visibility, reach and state rules).
INTERACTION_CODES = frozenset(c.value for c in FailureCode) - SEGMENTATION_CODES - NAVIGATION_CODES

#: Rule 2: a finished episode with at least this many failures, on at least this share of its
#: planner calls, gave its subgoals up (successful episodes of ``full`` fail on a few percent).
MIN_FAILURES = 3
FAILURE_SHARE = 0.1

FINISHED = frozenset({"stop", "subgoals_done"})
OUT_OF_BUDGET = frozenset({"max_steps", "max_decisions"})


def failure_groups(failures: dict[str, int], oracle_segmentation: bool = False) -> Counter[str]:
    """The failure counts summed by mode group (segmentation, interaction, navigation)."""
    groups: Counter[str] = Counter()
    for code, count in failures.items():
        if code in SEGMENTATION_CODES:
            groups[INTERACTION if oracle_segmentation else SEGMENTATION] += int(count)
        elif code in NAVIGATION_CODES:
            groups[NAVIGATION] += int(count)
        else:  # an interaction code, or one this version does not know
            groups[INTERACTION] += int(count)
    return groups


def failure_mode(result: EpisodeResult, oracle_segmentation: bool = False) -> str | None:
    """The failure mode of ``result`` by the rules of the module doc; None for a success.

    :param oracle_segmentation: the run segmented with the exact oracle (rule 6 cannot hold).
    """
    if result.success:
        return None
    if result.error:
        return ERROR
    failures: Any = result.extra.get("failures")
    counted = isinstance(failures, dict)
    groups = failure_groups(failures, oracle_segmentation) if counted else Counter()
    total = sum(groups.values())
    if result.stop_reason in FINISHED:
        if total >= MIN_FAILURES and total >= FAILURE_SHARE * result.planner_calls:
            return _largest(groups)
        return SEARCH if result.shortest_path_m is not None else MISALIGNMENT
    if not counted:
        return LIMIT if result.stop_reason in OUT_OF_BUDGET else UNKNOWN
    if total > 0:
        return _largest(groups)
    if result.stop_reason in OUT_OF_BUDGET:
        return SEARCH
    return UNKNOWN


def _largest(groups: Counter[str]) -> str:
    """The group with the most failures; ties go to the one listed first."""
    return max((SEGMENTATION, INTERACTION, NAVIGATION), key=lambda g: (groups[g], -MODES.index(g)))


def breakdown(results: Iterable[EpisodeResult], oracle: Iterable[str] = ()) -> Counter[str]:
    """How many failed episodes of ``results`` fall in each mode (a run's ``oracle`` settings
    tell whether its segmentation was the exact oracle)."""
    exact = "segmentation" in set(oracle)
    return Counter(mode for r in results if (mode := failure_mode(r, exact)) is not None)
