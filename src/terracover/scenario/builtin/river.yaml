# A river crossing the arena with two banks and an island, from a label image (maps/river.png:
# 320 x 200 pixels of 1 cm; colours name the terrains). Rabbits on the three ground components
# stay on them; turtles cross the water. The density pulls robots to the water's edge.
name: river
description: >-
  Raster terrain: a river, two banks and an island; a Gaussian mixture along the banks.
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
simulation: {dt: 0.033, steps: 1500, tolerance: 0.001, partition: capable, backend: exact}
