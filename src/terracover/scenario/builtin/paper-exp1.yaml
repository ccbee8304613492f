# The paper's first Robotarium experiment (Section V, Fig. 6): ground on the right half plane,
# water on the left; rabbits are ground robots, turtles amphibious.
# The paper gives no start positions; this team (5 rabbits, 5 turtles, all on the ground as the
# text says) is an assumption, see docs/scenarios.md.
name: paper-exp1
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
  - {species: rabbit, position: [0.4, 0.6]}
  - {species: rabbit, position: [0.8, 0.2]}
  - {species: rabbit, position: [1.2, -0.4]}
  - {species: rabbit, position: [0.6, -0.7]}
  - {species: rabbit, position: [1.4, 0.7]}
  - {species: turtle, position: [0.3, -0.2]}
  - {species: turtle, position: [1.0, 0.8]}
  - {species: turtle, position: [1.3, 0.1]}
  - {species: turtle, position: [0.9, -0.8]}
  - {species: turtle, position: [0.2, 0.3]}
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
