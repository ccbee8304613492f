# A lake with a peninsula of ground reaching into it and a narrow harbour inlet cut into the
# east shore, from polygons (maps/lake.geojson, the feature whose property terrain is "water");
# the ground is the rest of the arena. The density pulls robots to the shore.
name: lake
description: >-
  Vector terrain: a lake with a peninsula and a harbour; a Gaussian mixture along the shore.
arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}
terrains:
  - name: water
    map: {file: maps/lake.geojson}
  - name: ground
    rest: true
species:
  rabbit: {terrains: [ground]}
  turtle: {terrains: [ground, water]}
density:
  kind: mixture
  components:
    - {weight: 1.0, mean: [-1.06, 0.23], covariance: [[0.04, 0.0], [0.0, 0.04]]}
    - {weight: 1.0, mean: [-0.44, -0.02], covariance: [[0.04, 0.0], [0.0, 0.04]]}
    - {weight: 1.0, mean: [0.22, 0.5], covariance: [[0.04, 0.0], [0.0, 0.04]]}
    - {weight: 1.0, mean: [1.15, 0.04], covariance: [[0.04, 0.0], [0.0, 0.04]]}
    - {weight: 1.0, mean: [0.58, -0.12], covariance: [[0.04, 0.0], [0.0, 0.04]]}
    - {weight: 1.0, mean: [-0.35, -0.58], covariance: [[0.04, 0.0], [0.0, 0.04]]}
team:
  - {species: rabbit, position: [-1.4, 0.8]}
  - {species: rabbit, position: [-1.4, -0.8]}
  - {species: rabbit, position: [1.3, 0.7]}
  - {species: rabbit, position: [1.3, -0.7]}
  - {species: rabbit, position: [0.2, -0.9]}
  - {species: rabbit, position: [-0.44, 0.5]}
  - {species: rabbit, position: [1.0, 0.3]}
  - {species: turtle, position: [0.0, 0.0]}
  - {species: turtle, position: [-0.8, -0.2]}
  - {species: turtle, position: [1.45, 0.0]}
  - {species: turtle, position: [0.4, 0.85]}
controller: {gain: 3.0}
filter: {speed_limit: 0.2}
simulation: {dt: 0.033, steps: 1500, tolerance: 0.001, partition: capable, backend: exact}
