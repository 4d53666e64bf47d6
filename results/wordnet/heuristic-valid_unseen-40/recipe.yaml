name: full-wordnet
seed: 0
description: 'SAPIEN (valid_unseen by default) with oracle segmentation, Set-of-Mark
  markers, voxel semantic map, Annotated Semantic Map, rule-based task breakdown with
  WordNet for unseen words, the heuristic point-level planner and FMM.

  '
plugins: []
environment:
  type: sapien
  params:
    split: valid_unseen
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
  type: heuristic
  params:
    reach_m: 1.45
    navigate_done_m: 1.0
    min_target_pixels: 8
    marker_standoff_m: 0.6
    frontier_radius_m: 1.0
    max_interaction_retries: 3
    max_scan_rotations: 4
    search_after_explores: 8
    max_prior_trips: 6
    min_pitch_deg: -30.0
    max_pitch_deg: 60.0
    max_subgoal_decisions: 40
    max_decisions_without_subgoal: 6
    pitch_step_deg: 15.0
    default_walking_pitch_deg: 30.0
    face_tolerance_deg: 40.0
    aim_tolerance_deg: 20.0
    max_turns_to_face: 3
    max_surface_looks: 2
    max_near_looks_down: 2
    max_near_looks_up: 2
    max_retry_tilts: 2
    max_inside_looks: 3
    near_margin_m: 0.3
    max_navigate_failures: 2
    navigate: true
    max_near_tries: 8
    unreachable_retry_after: 6
    near_marker_slack_m: 0.6
    marker_min_gain_m: 0.2
    marker_too_close_m: 0.3
    marker_too_close_penalty: 1.0
    blocked_radius_m: 0.3
    revisit_radius_m: 0.75
    explore_reach_weight: 0.3
    explore_frontier_weight: 0.5
    explore_revisit_penalty: 2.0
    approach_clear_m: 0.6
    explore_clear_m: 1.0
    placed_match_m: 1.5
    sighting_match_m: 1.0
    region_match_m: 0.6
    searched_match_m: 0.6
    checked_match_m: 1.0
    usual_place_min_m: 1.0
    checked_arrival_m: 2.0
    usual_instances: 3
    usual_rank_penalty_m: 1.5
    unusual_container_penalty_m: 2.0
    max_container_view_tries: 4
    untiltable_near_tries: 99
run:
  episodes: 100
  max_steps: 1000
  max_failed_actions: 10
  max_local_steps: 40
  out_dir: /work/tmp/runs/heuristic-wordnet-valid100
  workers: 2
  backend: local
  address: null
  record: false
  threads: null
oracle:
- segmentation
