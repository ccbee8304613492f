# paper-exp2 with events to service (docs/scenarios.md#events): the paper's motivation. Events
# arrive at 0.25 per second at points drawn from phi; each goes to the robot whose cell holds it
# (among the robots that can reach it) and is reached along the shortest path inside that robot's
# accessible domain, through the same safety filter. Events on water go to turtles only.
name: paper-exp2-events
description: >-
  paper-exp2 with events to service: Poisson arrivals (0.25/s) drawn from phi, dispatched to
  the owner of their cell, reached along the shortest path inside its accessible domain.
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
events: {rate: 0.25, seed: 7, radius: 0.05, dispatch: owner}
