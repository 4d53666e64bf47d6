name: toy-grid
seed: 3
plugins: [toy_plugin.py]
environment:
  type: toy_grid
  params: {episodes: 6, size: 6}
planner:
  type: toy_greedy
run:
  max_steps: 60
