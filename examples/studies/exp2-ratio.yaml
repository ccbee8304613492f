# The ratio of rabbits to turtles against the cell definition on the paper's second experiment.
#
# Ten robots on paper-exp2's world (two non-convex ground regions in water); five mixes from
# 2 rabbits : 8 turtles to 8 : 2; both cell definitions; 20 random valid starts each. Runs that
# differ only in the cell definition share their seed, so each pair starts from the same
# positions. 5 x 2 x 20 = 200 runs of at most 300 steps (10 s of simulated time).
#
#   terracover study examples/studies/exp2-ratio.yaml --out studies/exp2-ratio
#   terracover study-report studies/exp2-ratio
name: exp2-ratio
description: >-
  Rabbits-to-turtles ratio x cell definition x 20 random starts on paper-exp2 (10 robots,
  at most 300 steps).
base: paper-exp2
seed: 2024
replicates: 20
fixed:
  team_size: 10
  steps: 300
  dynamics: single-integrator
grid:
  mix:
    - {rabbit: 2, turtle: 8}
    - {rabbit: 4, turtle: 6}
    - {rabbit: 5, turtle: 5}
    - {rabbit: 6, turtle: 4}
    - {rabbit: 8, turtle: 2}
  partition: [capable, paper]
