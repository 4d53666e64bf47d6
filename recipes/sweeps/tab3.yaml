# The paper's Tab. 3 ablation ladder, as far as the weight-free planner allows:
#   +RGB (view only) -> +markers -> +map (all with imperfect segmentation), then oracle
#   segmentation, then oracle goal. The heuristic planner always writes its chain of thought,
#   so there is no separate +CoT row, and it needs the view, so there is no text-only base row.
#   step-sweep recipes/sweeps/tab3.yaml                       (test_unseen, all 200 episodes)
#   step-sweep recipes/sweeps/tab3.yaml run.episodes=40 --resume
#   step-report runs/sweeps/tab3
name: tab3
description: Tab. 3 ladder on test_unseen with the heuristic planner
splits: [test_unseen]
overrides: [run.workers=2, run.episodes=null]
cells:
  - {name: rgb, recipe: ../rgb-only.yaml, overrides: ["segmenter={type: noisy, params: {base: gt}}"]}
  - {name: markers, recipe: ../no-map.yaml, overrides: ["segmenter={type: noisy, params: {base: gt}}"]}
  - {name: map, recipe: ../noisy-seg.yaml}
  - {name: oracle-seg, recipe: ../heuristic.yaml}
  - {name: oracle-goal, recipe: ../oracle-goal.yaml}
