# When a robot fails, against the cell definition, on the river: how much of the density is
# left unowned, how long until it is owned again, and how long until the cost recovers.
#
# The built-in river-failure's world and team (9 rabbits, 5 turtles; 'starts: base' keeps
# their positions, so the runs differ only in the schedule and the cells). One robot fails:
# the rabbit on the island (robot 8) or a turtle on the left bank (robot 9), early (5 s: the
# team still spreading) or late (15 s: nearly settled); both cell definitions. With `capable`
# cells the turtles take the failed rabbit's ground at the next sample; with the paper's cells
# a robot owns only points its own terrain holds, so what a failed turtle held on the water is
# nobody's until another turtle's cell grows over it. 2 x 2 x 2 = 8 runs of 900 steps (29.7 s).
#
#   terracover study examples/studies/river-failure.yaml --out studies/river-failure
#   terracover study-report studies/river-failure
name: river-failure
description: >-
  Failure (which robot, when) x cell definition on river-failure's world and team: unowned
  mass, time until owned again, cost recovery (900 steps).
base: river-failure
fixed:
  starts: base
  steps: 900
grid:
  schedule:                       # which robot: at time 0, then delayed
    - [{time: 0.0, fail: 8}]
    - [{time: 0.0, fail: 9}]
  schedule.delay: [5.0, 15.0]     # when: every event of the schedule this much later (s)
  partition: [capable, paper]
metrics: [final_cost, mission, min_barrier, terrain_violations, fallbacks]
