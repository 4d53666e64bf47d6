"""STEP-lite: a small learned pointing planner, trained here on STEP-CoT data and shipped with its weights."""
