# How fast a density may move before the team falls behind, against the team's size, on
# paper-exp2-moving.
#
# The built-in's Gaussian goes from the centre to the right, across to the left and back
# (0.107 m/s at its fastest); density.speed keeps that path and scales its times so that the
# fastest leg goes at 0.05, 0.1 or 0.2 m/s (the robots' speed limit is 0.2 m/s). Teams of 4,
# 8 and 12 random robots (the base's 6:4 rabbit:turtle mix), 2 random starts each. The metric
# is the tracking ratio: the cost over the converged static cost of the density at that time
# (1: caught up), every 150 samples (mission.reference_every). 3 x 3 x 2 = 18 runs of 900
# steps (29.7 s).
#
#   terracover study examples/studies/exp2-moving.yaml --out studies/exp2-moving
#   terracover study-report studies/exp2-moving
name: exp2-moving
description: >-
  Moving density's speed x team size on paper-exp2-moving: the cost over the converged static
  cost as the density moves (900 steps, 2 random starts per point).
base: paper-exp2-moving
seed: 2027
replicates: 2
fixed:
  steps: 900
grid:
  density.speed: [0.05, 0.1, 0.2]
  team_size: [4, 8, 12]
metrics: [final_cost, mission, min_barrier, terrain_violations, fallbacks]
