# Limited communication (issue 15): paper-exp2's world and team, but each robot hears only the
# robots within its communication radius and covers only its r-limited cell, the part of its
# terrain-aware cell within r/2 of it (a decentralised controller). Rabbits' radios reach 0.9 m,
# the turtles' 1.4 m. `python docs/scripts/communication.py` compares it with the centralised
# partition (docs/results.md, "Limited communication").
name: paper-exp2-comm
description: >-
  paper-exp2 with limited communication: r-limited cells, radius 0.9 m (turtles 1.4 m).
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
  turtle: {terrains: [ground, water], communication_radius: 1.4}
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
controller: {gain: 3.0, communication_radius: 0.9}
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
