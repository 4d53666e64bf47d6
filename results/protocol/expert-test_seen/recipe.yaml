name: expert
seed: 0
description: 'SAPIEN valid_unseen driven by the environment''s ground-truth expert
  (shortest action sequences); no perception, mapping or decomposition stages.

  '
plugins: []
environment:
  type: sapien
  params:
    split: test_seen
    episodes: null
    seed_start: 0
    task_types:
    - pick_and_place_simple
    - pick_two_obj_and_place
    - look_at_obj_in_light
    - pick_clean_then_place_in_recep
    - pick_heat_then_place_in_recep
    - pick_cool_then_place_in_recep
    - pick_and_place_with_movable_recep
    - objectnav
    rooms_min: 1
    rooms_max: 4
    width: 320
    height: 240
    hfov: 90.0
    eye_height: 1.5
    pitch: 30.0
    rotate_step_deg: 90.0
    reach_m: 1.5
    max_expert_steps: 600
    verify: true
    episodes_dir: auto
segmenter: null
marker_prompter: null
mapper: null
map_renderer: null
task_decomposer: null
local_planner: null
planner:
  type: expert
  params: {}
run:
  episodes: null
  max_steps: 1000
  max_failed_actions: 10
  max_local_steps: 40
  out_dir: runs/protocol/expert-test_seen
  workers: 2
  record: false
oracle:
- expert
