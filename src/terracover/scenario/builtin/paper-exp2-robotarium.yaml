# paper-exp2 as the Robotarium runs it: unicycle robots (GRITSbots: look-ahead point 0.05 m,
# body radius 0.055 m, 0.2 m/s), the whole body kept on its terrain, and collision barriers
# (0.17 m between look-ahead points). Starts face the arena's centre and keep every look-ahead
# point at least 0.105 m inside its terrain and the walls; three turtles are moved from paper-exp2's
# starts to keep 0.175 m from the walls and 0.35 m from each other (what the Robotarium export needs).
name: paper-exp2-robotarium
description: >-
  Non-convex subdomains: two ground regions and water, Gaussian density mu = 0, Sigma = 0.3 I.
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
  mean: [0.0, 0.0]
  covariance: [[0.3, 0.0], [0.0, 0.3]]
team:
  - {species: rabbit, position: [-1.3, 0.6], heading: -0.4324}
  - {species: rabbit, position: [-1.4, 0.0], heading: 0.0}
  - {species: rabbit, position: [-1.3, -0.6], heading: 0.4324}
  - {species: rabbit, position: [1.3, 0.5], heading: -2.7744}
  - {species: rabbit, position: [1.4, -0.1], heading: 3.0703}
  - {species: rabbit, position: [1.1, 0.8], heading: -2.5128}
  - {species: turtle, position: [-1.0, 0.3], heading: -0.2915}
  - {species: turtle, position: [-1.1, -0.3], heading: 0.2663}
  - {species: turtle, position: [1.4, -0.5], heading: 2.7986}
  - {species: turtle, position: [0.6, 0.8], heading: -2.2143}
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
