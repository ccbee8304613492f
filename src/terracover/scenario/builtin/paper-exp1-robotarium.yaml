# paper-exp1 as the Robotarium runs it: unicycle robots (GRITSbots: look-ahead point 0.05 m,
# body radius 0.055 m, 0.2 m/s), the whole body kept on its terrain, and collision barriers
# (0.17 m between look-ahead points). Starts face the arena's centre and keep every look-ahead
# point at least 0.105 m inside its terrain and the walls.
name: paper-exp1-robotarium
description: >-
  Convex subdomains: ground x >= 0 and water x < 0, Gaussian density mu = 0, Sigma = 0.3 I.
arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}
terrains:
  - name: ground
    regions:
      - ["x >= 0"]
  - name: water
    rest: true
species:
  rabbit: {terrains: [ground]}
  turtle: {terrains: [ground, water]}
density:
  kind: gaussian
  mean: [0.0, 0.0]
  covariance: [[0.3, 0.0], [0.0, 0.3]]
team:
  - {species: rabbit, position: [0.4, 0.6], heading: -2.1588}
  - {species: rabbit, position: [0.8, 0.2], heading: -2.8966}
  - {species: rabbit, position: [1.2, -0.4], heading: 2.8198}
  - {species: rabbit, position: [0.6, -0.7], heading: 2.2794}
  - {species: rabbit, position: [1.4, 0.7], heading: -2.6779}
  - {species: turtle, position: [0.3, -0.2], heading: 2.5536}
  - {species: turtle, position: [1.0, 0.8], heading: -2.4669}
  - {species: turtle, position: [1.3, 0.1], heading: -3.0648}
  - {species: turtle, position: [0.9, -0.8], heading: 2.4150}
  - {species: turtle, position: [0.2, 0.3], heading: -2.1588}
# The paper does not state k; k = 3 converges (max |p_i - c_i| < 1 mm) within 1000 steps.
dynamics: {kind: unicycle, lookahead: 0.05, body_radius: 0.055, max_linear: 0.2}
controller: {gain: 3.0}
filter:
  alpha: {kind: cubic, coefficient: 100.0}
  speed_limit: 0.2
  combine: each
  walls: true
  collisions: true
  safety_distance: 0.17
simulation:
  dt: 0.033
  steps: 1500
  tolerance: 0.001
  partition: capable
  backend: exact
