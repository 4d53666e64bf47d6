# Ablation: ground-truth subgoals instead of parsing the instruction (the paper's "Oracle Goal").
extends: heuristic.yaml
name: oracle-goal
task_decomposer: {type: oracle}
