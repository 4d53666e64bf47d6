# Ablation: ground-truth subgoals instead of parsing the instruction (the paper's "Oracle Goal").
extends: full.yaml
name: oracle-goal
task_decomposer: {type: oracle}
