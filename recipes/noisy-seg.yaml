# Ablation: imperfect perception: the gt segmenter wrapped with missed instances, confusions,
# ragged boundaries and floor errors (instead of the paper's "Oracle Seg.").
extends: heuristic.yaml
name: noisy-seg
segmenter: {type: noisy, params: {base: gt}}
