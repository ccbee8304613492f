# paper-exp2's terrains and team covering a survey heat map instead of a Gaussian: a raster
# density from a grayscale image (maps/heat.png: 64 x 40 pixels of 5 cm, row 0 at the top; a
# village by the left ground region, a road along the right one, a ford in the water). Every
# pixel is a rectangle of constant density, integrated exactly (docs/scenarios.md).
name: heatmap
description: >-
  Raster density: paper-exp2's terrains and team covering a 64 x 40 survey heat map.
arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}
terrains:
  - name: ground
    regions:
      - ["2*x**2 - y**2 - 1 >= 0", "x < 0"]
      - ["x + y**2 - 1 >= 0", "x + y - 0.7 >= 0"]
  - name: water
    rest: true
species:
  rabbit: {terrains: [ground]}
  turtle: {terrains: [ground, water]}
density:
  kind: raster
  file: maps/heat.png
team:
  - {species: rabbit, position: [-1.3, 0.6]}
  - {species: rabbit, position: [-1.4, 0.0]}
  - {species: rabbit, position: [-1.3, -0.6]}
  - {species: rabbit, position: [1.3, 0.5]}
  - {species: rabbit, position: [1.4, -0.1]}
  - {species: rabbit, position: [1.1, 0.8]}
  - {species: turtle, position: [-1.0, 0.3]}
  - {species: turtle, position: [-1.2, -0.3]}
  - {species: turtle, position: [1.45, -0.5]}
  - {species: turtle, position: [0.6, 0.85]}
# The paper does not state k; k = 3 converges (max |p_i - c_i| < 1 mm) within 1000 steps.
controller: {gain: 3.0}
filter:
  alpha: {kind: cubic, coefficient: 100.0}
  speed_limit: 0.2
  combine: each
  walls: true
simulation:
  dt: 0.033
  steps: 1500
  tolerance: 0.001
  partition: capable
  backend: exact
