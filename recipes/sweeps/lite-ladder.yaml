# The paper's Tab. 3 ladder with learned planners (docs/step-lite.md, "The learned ladder"):
# each row is its own STEP-lite model (recipes/chains/lite-ladder.yaml makes them), run with
# recipes/full.yaml (oracle segmentation on every row, its decoding rules on every row), then
# dagger-s4 (the same recipe with DAgger rounds 1-4 of data; shipped when the ladder was run, and
# made in runs/train/dagger-s4 by scripts/lite_chain.py), the heuristic (recipes/heuristic.yaml),
# and the oracle-goal rows. Each learned cell pins its weights' SHA-256.
#   .venv/bin/python scripts/lite_chain.py recipes/chains/lite-ladder.yaml
#   step-sweep recipes/sweeps/lite-ladder.yaml                 (test_unseen, all 200 episodes)
#   step-report runs/sweeps/lite-ladder
name: lite-ladder
description: the learned Tab. 3 ladder on test_unseen (STEP-lite, one model per row)
splits: [test_unseen]
overrides: [run.workers=2, run.episodes=null]
cells:
  - name: view-only-no-walk
    recipe: ../full.yaml
    overrides: [planner.params.weights=runs/train/ladder-view-only-no-walk/model.safetensors,
                planner.params.sha256=ed8d90392ba06603c58d2d62888f74f5eb343885a3c4b6d883fafd516aac550c]
  - name: view-only
    recipe: ../full.yaml
    overrides: [planner.params.weights=runs/train/ladder-view-only/model.safetensors,
                planner.params.sha256=a2971ad2e3b0d9cad296ed3a8d4216c95e14165115629993d8e9c9df1721ff99]
  - name: markers
    recipe: ../full.yaml
    overrides: [planner.params.weights=runs/train/ladder-no-map/model.safetensors,
                planner.params.sha256=0fce40a5a81196142e3146c6d81b1fbf15ac9d68c7327115e8624671ba7c83a8]
  - name: map
    recipe: ../full.yaml
    overrides: [planner.params.weights=runs/train/ladder-no-cot/model.safetensors,
                planner.params.sha256=052b204ee18ab91aa6f5ee01ec1c008b108212176804ff1f7b9d9f1bf44fe43c]
  - name: cot
    recipe: ../full.yaml
    overrides: [planner.params.weights=runs/train/ladder-no-stream-b/model.safetensors,
                planner.params.sha256=7c726085b054e0b2d5907487bf0046f0d684a4865c0d8c678b10d071ed8a1373]
  - name: stream-b
    recipe: ../full.yaml
    overrides: [planner.params.weights=runs/train/ladder-full/model.safetensors,
                planner.params.sha256=7fde4d83a0f2d22569d3951fbaf556c60fe06aef313de0728efaf14877ce8baf]
  - name: cot-seed1
    recipe: ../full.yaml
    overrides: [planner.params.weights=runs/train/ladder-no-stream-b-seed1/model.safetensors,
                planner.params.sha256=0565ebe4562a630c19ccc01af127befdeaf80d62fa3d4e2338285bb5085ed1a0]
  - name: stream-b-seed1
    recipe: ../full.yaml
    overrides: [planner.params.weights=runs/train/ladder-full-seed1/model.safetensors,
                planner.params.sha256=cfa767e2bc49d9c4e389a1232bc7a142abc34914d286ec62c014c8de60c888ea]
  - name: dagger
    recipe: ../full.yaml
    overrides: [planner.params.weights=runs/train/dagger-s4/model.safetensors,
                planner.params.sha256=d3d4ba2ccd4c807da3605e0b2f1efd45243d58757f86c12809853062590aa4d2]
  - name: heuristic
    recipe: ../heuristic.yaml
  - name: stream-b-oracle-goal
    recipe: ../full.yaml
    overrides: [task_decomposer.type=oracle, planner.params.weights=runs/train/ladder-full/model.safetensors,
                planner.params.sha256=7fde4d83a0f2d22569d3951fbaf556c60fe06aef313de0728efaf14877ce8baf]
  - name: dagger-oracle-goal
    recipe: ../full.yaml
    overrides: [task_decomposer.type=oracle, planner.params.weights=runs/train/dagger-s4/model.safetensors,
                planner.params.sha256=d3d4ba2ccd4c807da3605e0b2f1efd45243d58757f86c12809853062590aa4d2]
  - name: heuristic-oracle-goal
    recipe: ../oracle-goal.yaml
