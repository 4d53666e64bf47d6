# step-lite-visits plus the containers: two more choices, open and close a container in view, and a
# head that names its category. The search teacher (the heuristic's search_containers and
# close_after_search) opens drawers, cabinets and fridges while the subgoal's object is not found
# and closes them after; without these choices the trainer drops those labels as
# foreign_interaction (issue 24: 561 train labels of rounds 0-2), so the learner imitates a search
# without its strongest move. The planner opens or closes only categories the segmentation shows.
#   step-train recipes/train/step-lite-containers.yaml data.dataset=data/dagger600 threads=2
extends: step-lite-visits.yaml
name: step-lite-containers
model: {containers: true}
