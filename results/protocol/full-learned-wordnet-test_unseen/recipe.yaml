name: full-learned-wordnet
seed: 0
description: 'SAPIEN (valid_unseen by default) with oracle segmentation, Set-of-Mark
  markers, voxel semantic map, Annotated Semantic Map, rule-based task breakdown,
  the STEP-lite learned planner and FMM.

  '
plugins: []
environment:
  type: sapien
  params:
    split: test_unseen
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
segmenter:
  type: gt
  params:
    categories: []
    traversable: []
marker_prompter:
  type: som
  params:
    step_m: 0.25
    max_forward_m: 3.0
    max_lateral_m: 2.0
    floor_z: 0.0
    depth_tolerance_m: 0.15
    clearance_px: 2
    overhead_check: true
    overhead_radius_m: 0.1
    min_spacing_px: null
    marker_radius_px: null
    max_markers: 60
mapper:
  type: voxel
  params:
    resolution_m: 0.05
    shape:
    - 480
    - 480
    origin: start
    fixed_origin:
    - -12.0
    - -12.0
    floor_z: 0.0
    obstacle_min_height_m: 0.1
    obstacle_above_camera_m: 0.1
    max_depth_m: 5.0
    segmented_obstacles: true
    pixel_stride: 1
    fill_gaps_m: 0.5
    min_points: 1
    categories: []
map_renderer:
  type: asm
  params:
    dilation_m: 0.1
    window_m: 12.0
    image_px: 480
    heading_normalization: true
    trajectory: true
    legend: true
    legend_width_px: 150
    max_labels: 24
    min_region_cells: 2
    focus_only: false
    coarse_categories: []
    layout_iterations: 20
task_decomposer:
  type: wordnet
  params:
    use_step_instructions: false
    data_dir: null
local_planner:
  type: fmm
  params:
    dilation_cells: 2
    slow_band_cells: 4
    slow_speed: 0.35
    move_clearance_m: 0.2
    point_tolerance_m: 0.25
    category_tolerance_m: 1.0
    move_step_m: 0.25
    rotation_step_deg: null
    collision_width_m: 0.4
    collision_depth_m: 0.15
    lookahead_cells: 5
    crop_margin_m: 2.0
    agent_radius_cells: 1
    held_object_clearance_m: 0.5
    reuse_field: true
    band_margin: 24.0
    max_no_progress: 8
planner:
  type: step_lite
  params:
    weights: null
    sha256: null
    ensemble: []
    device: cpu
    threads: 1
    avoid_failed: true
    temperature: 0.0
    seed: 0
    min_container_pixels: 8
    container_reach_m: 1.45
    interact_in_reach: false
    remember_openings: true
    avoid_repeats: true
    stop_without_subgoal: true
    walk_once: true
    marginal_choices: false
    fetch_another: true
    remember_pitch_limits: false
    move_clear_m: null
    final_stop_m: 1.0
    prompt:
      use_rgb: true
      use_markers: true
      use_map: true
      use_cot: true
      history_length: 8
      max_image_side: 640
      list_markers: true
run:
  episodes: null
  max_steps: 1000
  max_failed_actions: 10
  max_local_steps: 40
  out_dir: /work/tmp/runs/learned-wordnet-test_unseen
  workers: 2
  backend: local
  address: null
  record: false
  threads: null
oracle:
- segmentation
