# step-lite-containers plus the navigate choice: walk to a category the map shows (the local
# planner goes to its nearest instance), with a head that names the category. Its labels come
# from rounds made with recipes/data/dagger-navigate.yaml (the search teacher's walks to usual
# places and containers); rounds without them train the rest as before. Outside the paper's
# action space (Eq. 8); docs/step-lite.md, "The teacher in the learner's action space".
#   step-train recipes/train/step-lite-navigate.yaml data.dataset=data/dagger600 threads=2
extends: step-lite-containers.yaml
name: step-lite-navigate
model: {navigate: true}
