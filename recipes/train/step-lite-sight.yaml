# step-lite-navigate with the settings of DAgger chain B (docs/step-lite.md: loss.container_choices,
# walk_to_mapped, search_rule, search_age, mapped, memory, tilt, weight_decay) and the sight part:
# what the view shows by depth (step_plugins.data.sight: the target and receptacle in view, in
# reach, how far, where; the free floor ahead), which the heuristic tests before it acts and the
# pixels alone do not carry. Needs a dataset whose samples store meta.sight (step-data of
# 2026-12-25 or later). dagger-s2-sight is this recipe on rounds 0-2 of data/sight600:
#   step-data recipes/data/dagger-navigate.yaml data.onpolicy.round=0 environment.params.episodes=600 run.out_dir=data/sight600 run.episodes=400
#   (rounds 1 and 2 driven by dagger-b0 and dagger-b1: the round commands in docs/step-lite.md)
#   step-train recipes/train/step-lite-sight.yaml data.dataset=data/sight600
extends: step-lite-navigate.yaml
name: step-lite-sight
data: {walk_to_mapped: true, search_rule: true}
model: {search_age: true, mapped: true, memory: true, tilt: true, sight: true}
loss: {container_choices: 8}
weight_decay: 0.05
epochs: 6
