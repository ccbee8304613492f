# paper-exp2 with a density that moves: the Gaussian's mean goes from the centre to the right,
# across to the left and back along the x axis, at most 0.11 m/s (the robots' speed limit is
# 0.2 m/s). The controller tracks phi(t) (Lloyd's rule on the current density); the summary
# compares the cost with the converged static cost at each reference time.
# The paper's second Robotarium experiment (Section V, Fig. 7): two non-convex ground regions
#   left:  2 x^2 - y^2 - 1 >= 0 with x < 0
#   right: x + y^2 - 1 >= 0 and x + y - 0.7 >= 0
# and water everywhere else. The paper gives no start positions; this team (3 rabbits on each
# ground region, 4 turtles starting on the ground) is an assumption, see docs/scenarios.md.
name: paper-exp2-moving
description: >-
  paper-exp2 with the Gaussian's mean moving along the x axis (a density that moves).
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
  kind: moving
  components:
    - covariance: [[0.3, 0.0], [0.0, 0.3]]
      path:
        - {time: 0.0, mean: [0.0, 0.0]}
        - {time: 15.0, mean: [0.8, 0.0]}
        - {time: 30.0, mean: [-0.8, 0.0]}
        - {time: 45.0, mean: [0.0, 0.0]}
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
  steps: 1800
  tolerance: 0.001
  partition: capable
  backend: exact
mission: {reference_every: 150}
