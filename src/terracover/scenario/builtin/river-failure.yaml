# The river scenario (see river.yaml) with robots that fail and join: at 8 s the rabbit on the
# island (robot 8) fails, at 12 s a turtle (robot 10), and at 20 s a new turtle joins on the
# right bank (robot 14). The partition re-forms at the next sample after each event; the
# summary reports the mass left unowned, the time until it is owned again and the time until
# the cost is back within 5% of the converged cost of the new team.
name: river-failure
description: >-
  The river scenario with two robots failing and one joining during the run.
arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}
raster:
  file: maps/river.png
  colors: {ground: "#9ccc65", water: "#1e5aa8"}
  connectivity: 4
species:
  rabbit: {terrains: [ground]}
  turtle: {terrains: [ground, water]}
density:
  kind: mixture
  components:
    - {weight: 1.0, mean: [-0.62, -0.6], covariance: [[0.04, 0.0], [0.0, 0.04]]}
    - {weight: 1.0, mean: [-0.07, -0.6], covariance: [[0.04, 0.0], [0.0, 0.04]]}
    - {weight: 1.0, mean: [-0.2, 0.6], covariance: [[0.04, 0.0], [0.0, 0.04]]}
    - {weight: 1.0, mean: [0.49, 0.6], covariance: [[0.04, 0.0], [0.0, 0.04]]}
    - {weight: 1.0, mean: [-0.4, 0.0], covariance: [[0.04, 0.0], [0.0, 0.04]]}
    - {weight: 1.0, mean: [0.2, 0.0], covariance: [[0.04, 0.0], [0.0, 0.04]]}
team:
  - {species: rabbit, position: [-1.2, 0.5]}
  - {species: rabbit, position: [-1.3, -0.4]}
  - {species: rabbit, position: [-0.9, 0.0]}
  - {species: rabbit, position: [-1.0, -0.8]}
  - {species: rabbit, position: [1.0, 0.5]}
  - {species: rabbit, position: [1.2, -0.3]}
  - {species: rabbit, position: [0.8, -0.7]}
  - {species: rabbit, position: [0.7, 0.2]}
  - {species: rabbit, position: [0.0, 0.15]}
  - {species: turtle, position: [-1.4, 0.9]}
  - {species: turtle, position: [1.4, 0.9]}
  - {species: turtle, position: [1.4, -0.9]}
  - {species: turtle, position: [-1.4, -0.9]}
  - {species: turtle, position: [0.9, 0.0]}
controller: {gain: 3.0}
filter: {speed_limit: 0.2}
simulation: {dt: 0.033, steps: 1200, tolerance: 0.001, partition: capable, backend: exact}
schedule:
  - {time: 8.0, fail: 8}
  - {time: 12.0, fail: 10}
  - {time: 20.0, join: {species: turtle, position: [1.2, 0.0]}}
mission: {reference_every: 100}
