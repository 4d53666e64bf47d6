# The DAgger chain that makes the shipped STEP-lite weights (dagger-s5; docs/step-lite.md,
# "Reproduce the shipped weights"): round 0 by the teacher alone, then each model trained from
# scratch on the rounds so far drives the next round. Each step runs its record's frozen recipe;
# `scripts/lite_chain.py` runs the steps in order and checks each against its record.
description: rounds 0-5 of data/sight600 and the six models between them (chain B's first two, then with sight)
ships: plugins/lite/weights/step-lite.safetensors
steps:
  - {kind: data, record: results/lite/sight/data/round-00}
  # dagger-b0 and -b1 were trained on data/dagger600, whose rounds 0-2 are data/sight600's but
  # for meta.sight (compared sample by sample), which a network without the sight part ignores
  - {kind: train, record: results/lite/chain-b/train/dagger-b0, overrides: [data.dataset=data/sight600]}
  - {kind: data, record: results/lite/sight/data/round-01}
  - {kind: train, record: results/lite/chain-b/train/dagger-b1, overrides: [data.dataset=data/sight600]}
  - {kind: data, record: results/lite/sight/data/round-02}
  - {kind: train, record: results/lite/sight/train/dagger-s2-sight}
  - {kind: data, record: results/lite/sight/data/round-03}
  - {kind: train, record: results/lite/sight/train/dagger-s3}
  - {kind: data, record: results/lite/sight/data/round-04}
  - {kind: train, record: results/lite/sight/train/dagger-s4}
  # round 5 is driven by dagger-s4 with the decoding rules it shipped with (remember_openings,
  # fetch_another, final_stop_m 1.0), as recorded in round 5's recipe
  - {kind: data, record: results/lite/sight/data/round-05}
  - {kind: train, record: results/lite/sight/train/dagger-s5}
