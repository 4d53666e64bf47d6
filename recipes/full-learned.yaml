# The old name of recipes/full.yaml (STEP-lite with its decoding rules), from before full.yaml ran
# the learned planner (2026-12-25). Kept so that commands and sweeps written for it keep working;
# prefer recipes/full.yaml.
#   step-run recipes/full-learned.yaml
extends: full.yaml
name: full-learned
