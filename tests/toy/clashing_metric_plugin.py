"""Test-only metrics plugin whose key collides with a core metric."""

from step_framework import hookimpl


@hookimpl
def step_compute_metrics(results):
    return {"sr": 0.0}
