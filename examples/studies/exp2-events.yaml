# Response time to events against the rabbit:turtle mix and the cell definition on paper-exp2:
# the paper's argument (a team spread so that a robot that can reach an event gets there fast),
# measured.
#
# Ten robots on paper-exp2's world; events arrive at 0.5 per second at points drawn from phi
# (mostly water: the Gaussian sits between the two ground regions) and go to the robot whose cell
# holds them (dispatch: owner); three mixes; both cell definitions. Each point runs 3 event
# sequences (events.seed, drawn) x 2 random valid starts (replicates); runs that differ only in
# the cell definition share their starts and their events. 3 x 2 x 3 x 2 = 36 runs of 600 steps
# (19.8 s of simulated time, about 10 events each; the first ones arrive while the team is still
# spreading from its random starts).
#
#   terracover study examples/studies/exp2-events.yaml --out studies/exp2-events --workers 0
#   terracover study-report studies/exp2-events
name: exp2-events
description: >-
  Response time to events x rabbit:turtle mix x cell definition on paper-exp2-events (10
  robots, events at 0.5/s from phi, 600 steps, 3 event sequences x 2 random starts per point).
base: paper-exp2-events
seed: 2026
replicates: 2
fixed:
  team_size: 10
  steps: 600
  event_rate: 0.5
  dispatch: owner
grid:
  mix:
    - {rabbit: 2, turtle: 8}
    - {rabbit: 5, turtle: 5}
    - {rabbit: 8, turtle: 2}
  partition: [capable, paper]
sample:
  samples: 3
  events.seed: {integers: [0, 1000000]}
metrics: [final_cost, events, min_barrier, terrain_violations, arena_violations, fallbacks]
