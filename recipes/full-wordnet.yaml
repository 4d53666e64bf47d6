# recipes/heuristic.yaml with the `wordnet` task decomposer: the rules parser after words it has never
# seen are mapped onto the vocabulary's through WordNet (Debian's wordnet-base and
# wordnet-sense-index, read by nltk; scripts/setup.sh installs both; docs/planning.md).
#   step-run recipes/full-wordnet.yaml
#   step-run recipes/full-wordnet.yaml environment.params.split=test_unseen run.episodes=null run.workers=2
# Same stages and ground truth as heuristic.yaml (oracle setting: the gt segmenter); only the decomposer differs.
extends: heuristic.yaml
name: full-wordnet
description: >
  SAPIEN (valid_unseen by default) with oracle segmentation, Set-of-Mark markers, voxel semantic map,
  Annotated Semantic Map, rule-based task breakdown with WordNet for unseen words, the heuristic
  point-level planner and FMM.
task_decomposer: {type: wordnet}
