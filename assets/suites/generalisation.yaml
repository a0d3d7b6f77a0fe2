# Generalisation as a curve, an experiment beyond the paper: train on N = 1, 4, 16 or 64
# generated tracks with the same budget of car-ticks, then drive each run's best on held-out
# tracks of five families the generator makes (generator seeds from 2**32 on, which training
# never draws). `symnav reproduce --suite generalisation`; docs/generalisation.md.
suite: generalisation
title: "symnav: held-out success against the number of training tracks"
seeds: 5
generations: 100000  # the car-tick budget ends every run
set:
  - sensor.backend=batched
  - ga.population=50
  - run.stop_on_success=false
  - run.car_tick_budget=6000000
experiments:
  - id: generalisation
    title: Held-out success against the size of the training set, at one budget of car-ticks
    section: "beyond the paper"
    curve: training tracks
    kinds: [symmetric, unconstrained]
    settings:
      - {name: n1, x: 1, set: ["track.names=[generated:1]"]}
      - {name: n4, x: 4, set: ["track.names=[generated:4]"]}
      - {name: n16, x: 16, set: ["track.names=[generated:16]"]}
      - {name: n64, x: 64, set: ["track.names=[generated:64]"]}
    evaluate:
      - "generated:20"
      - "generated:20,lane_widths=69-72"
      - "generated:20,lane_widths=110-150"
      - "generated:20,steps=2"
      - "generated:20,both_sides"
    claims: []
