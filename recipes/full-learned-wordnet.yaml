# recipes/full.yaml (STEP-lite) with the `wordnet` task decomposer: the rules parser after words it
# has never seen are mapped onto the vocabulary's through WordNet (docs/planning.md). The same
# change as recipes/full-wordnet.yaml makes to the heuristic pipeline.
#   step-run recipes/full-learned-wordnet.yaml
#   step-run recipes/full-learned-wordnet.yaml environment.params.split=test_unseen run.episodes=null run.workers=2
# Same stages and ground truth as full.yaml (oracle setting: the gt segmenter); only the decomposer
# differs. Measured (docs/step-lite.md, "With the wordnet decomposer"): results/wordnet/,
# results/protocol/full-learned-wordnet-test_unseen.
extends: full.yaml
name: full-learned-wordnet
description: >
  SAPIEN (valid_unseen by default) with oracle segmentation, Set-of-Mark markers, voxel semantic map,
  Annotated Semantic Map, rule-based task breakdown with WordNet for unseen words, the STEP-lite
  learned planner and FMM.
task_decomposer: {type: wordnet}
