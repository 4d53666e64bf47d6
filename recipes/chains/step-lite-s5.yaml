# The shipped chain (step-lite.yaml) one round further: round 5 of data/sight600, driven by the
# shipped dagger-s4 with its deployed rules (remember_openings, fetch_another, final_stop_m 1.0),
# then dagger-s5 trained from scratch on rounds 0-5 (docs/step-lite.md, "Round 5 and dagger-s5").
# Not shipped: the last training is checked against its record only.
description: rounds 0-5 of data/sight600 and the six models between them (the shipped chain, then round 5 and dagger-s5)
steps:
  - {kind: data, record: results/lite/sight/data/round-00}
  - {kind: train, record: results/lite/chain-b/train/dagger-b0, overrides: [data.dataset=data/sight600]}
  - {kind: data, record: results/lite/sight/data/round-01}
  - {kind: train, record: results/lite/chain-b/train/dagger-b1, overrides: [data.dataset=data/sight600]}
  - {kind: data, record: results/lite/sight/data/round-02}
  - {kind: train, record: results/lite/sight/train/dagger-s2-sight}
  - {kind: data, record: results/lite/sight/data/round-03}
  - {kind: train, record: results/lite/sight/train/dagger-s3}
  - {kind: data, record: results/lite/sight/data/round-04}
  - {kind: train, record: results/lite/sight/train/dagger-s4}
  - {kind: data, record: results/lite/sight/data/round-05}
  - {kind: train, record: results/lite/sight/train/dagger-s5}
