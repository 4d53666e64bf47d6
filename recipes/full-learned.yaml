# recipes/full.yaml with a learned planner: STEP-lite, trained here on our own STEP-CoT data
# (train layouts only: five DAgger rounds, recipes/chains/step-lite.yaml) and shipped in
# plugins/lite/weights/ (checked by hash; docs/step-lite.md). The decoding rules it runs with were
# chosen on valid_unseen: no opening of a container it opened (remember_openings), not the object it
# put down (fetch_another), ObjectNav's stop only with the target in view within 1 m (final_stop_m).
#   step-run recipes/full-learned.yaml
#   step-run recipes/full-learned.yaml environment.params.split=test_unseen run.episodes=null run.workers=2
# Same stages and ground truth as full.yaml (oracle setting: the gt segmenter); only the planner differs.
extends: full.yaml
name: full-learned
description: >
  SAPIEN (valid_unseen by default) with oracle segmentation, Set-of-Mark markers, voxel semantic map,
  Annotated Semantic Map, rule-based task breakdown, the STEP-lite learned planner and FMM.
planner:
  type: step_lite
  params: {remember_openings: true, fetch_another: true, final_stop_m: 1.0}
