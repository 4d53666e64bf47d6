# step-lite-plan plus the visit counts: how many earlier decisions of the episode were taken near
# each marker and near the agent (step_plugins.data.visits). The search teacher (the heuristic's
# explorer) penalises markers near the places it walked to; without this input the network cannot
# see that fact, and a search whose map has stopped growing repeats the same circle of markers
# until the step limit (issue 24: 37 of 100 valid_unseen episodes of the plan model).
#   step-train recipes/train/step-lite-visits.yaml data.dataset=data/dagger600 threads=2
extends: step-lite-plan.yaml
name: step-lite-visits
model: {visits: true}
