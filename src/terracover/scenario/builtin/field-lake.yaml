# A field-scale world in metres: a 500 m x 300 m site with a 240 m lake (maps/field-lake.geojson,
# a polygon in metres), ground as the rest; a density along the shore; eight robots at 2 m/s, steps of 0.1 s. Every length
# the code picks by itself (barrier spacing, check grid, quadrature sub-edges, polygon
# tolerance) follows the arena's size, the speed and dt; the alpha coefficient is scaled as its
# unit 1/(s m^2) says: 100 at the Robotarium's scale, 100 / 100^2 here.
name: field-lake
description: >-
  Field scale: a 500 m x 300 m site with a 240 m lake; eight robots at 2 m/s.
arena: {xmin: 0, xmax: 500, ymin: 0, ymax: 300}
terrains:
  - name: water
    map: {file: maps/field-lake.geojson}
  - name: ground
    rest: true
species:
  rabbit: {terrains: [ground]}
  turtle: {terrains: [ground, water]}
density:
  kind: mixture
  components:
    - {weight: 1.0, mean: [130, 150], covariance: [[400, 0], [0, 400]]}
    - {weight: 1.0, mean: [370, 150], covariance: [[400, 0], [0, 400]]}
    - {weight: 1.0, mean: [250, 75], covariance: [[400, 0], [0, 400]]}
    - {weight: 1.0, mean: [250, 225], covariance: [[400, 0], [0, 400]]}
team:
  - {species: rabbit, position: [20, 20]}
  - {species: rabbit, position: [20, 280]}
  - {species: rabbit, position: [480, 20]}
  - {species: rabbit, position: [480, 280]}
  - {species: rabbit, position: [250, 10]}
  - {species: turtle, position: [250, 150]}
  - {species: turtle, position: [250, 290]}
  - {species: turtle, position: [10, 150]}
controller: {gain: 3.0}
filter:
  speed_limit: 2.0
  alpha: {kind: cubic, coefficient: 0.01}
simulation: {dt: 0.1, steps: 1000, tolerance: 0.1, partition: capable, backend: exact}
