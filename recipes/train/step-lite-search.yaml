# STEP-lite with the parts issue 24 adds (docs/step-lite.md, "Where to look, failures, CoT"):
# a where-to-look head trained on the true instance positions of train layouts (meta.where),
# the failure inputs (the last failure code, how each recent decision went) and the chain of
# thought fed into the decision (teacher-forced in training, its own at inference).
# It does not replace the shipped weights (export: null) until it beats them at full scale.
#   step-train recipes/train/step-lite-search.yaml
#   step-train recipes/train/step-lite-search.yaml name=lite-search-no-cot model.cot_condition=false
#   step-train recipes/train/step-lite-search.yaml name=lite-search-no-where model.where=false
# The data needs meta.where: a dataset made by step-data before it trains everything but the
# where-to-look head (its loss is then 0).
extends: step-lite.yaml
name: step-lite-search
model: {where: true, failure_inputs: true, cot_condition: true}
loss: {where: 0.5}
cot_forcing: 1.0
export: null
