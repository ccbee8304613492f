# The paper's second experiment's world and team (see paper-exp2.yaml) with a sharp density
# whose mass lies in the water just left of the right ground region's non-convex edge: the
# parabola x = 1 - y^2 near its vertex (1, 0), beside the corner (0.942, -0.242) where it meets
# the line x + y = 0.7. The right rabbits' capable cells then have their centroids in the
# water, so their terrain barriers bind (in the paper's two experiments they never do: the
# centroids lie on the rabbits' own ground, and every filter intervention is speed limiting).
name: paper-exp2-water
description: >-
  The paper's experiment 2 world with the density's mass in the water beside the right ground
  region's non-convex edge (mu = (0.85, -0.1), Sigma = 0.01 I): the rabbits' barriers bind.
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
  kind: gaussian
  mean: [0.85, -0.1]
  covariance: [[0.01, 0.0], [0.0, 0.01]]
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
