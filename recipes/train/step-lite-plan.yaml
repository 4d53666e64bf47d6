# step-lite-search plus the plan position: how many subgoals follow the current one. A
# navigation that an interaction follows ends within reach (1.5 m); ObjectNav's navigation, the
# plan's last subgoal, must end within 1.0 m of the object. Without this input the two look the
# same to the network (issue 24: ObjectNav 0/7 for every round model, all stopping early).
#   step-train recipes/train/step-lite-plan.yaml data.dataset=data/dagger600 threads=2
extends: step-lite-search.yaml
name: step-lite-plan
model: {plan_position: true}
