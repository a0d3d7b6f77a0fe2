# One driver for the generator's whole range (docs/generalisation.md, "An all-terrain driver"):
#   symnav train --config all-terrain --seed S        (about 8 minutes on 2 cores)
# Each choice below and what it measured to buy is in docs/generalisation.md.
track:
  names:  # 16 tracks, drawn afresh every 5 generations from the run's seed
    - generated:4,lane_widths=69-150              # the generator's range of widths
    - generated:3,lane_widths=69-80               # narrow lanes, down to the narrowest
    - generated:3,lane_widths=69-150,steps=2      # one-lane steps
    - generated:3,lane_widths=69-150,branches=2   # dead-end branches at T junctions
    - generated:3,lane_widths=69-150,both_sides   # obstacle pairs against both walls
  resample_every: 5
  validation:  # the final driver: every generation's best drives these once the run ends, and
    # the one that reaches most goals becomes best.yaml (docs/generalisation.md): 20 tracks of
    # each held-out family, on generator seeds of their own (neither training's nor held-out's)
    - generated:20
    - generated:20,lane_widths=69-72
    - generated:20,lane_widths=110-150
    - generated:20,steps=2
    - generated:20,branches=2
    - generated:20,both_sides
sensor:
  goal_bearing: true  # the route bearing at its default gain (16): junctions need it
  backend: batched    # the same readings as pymunk's, faster (docs/performance.md)
episode:
  aggregate: min      # the worst track's fitness: no track is traded for the others
ga:
  population: 200
run:
  generations: 60
  stop_on_success: false  # every draw is learned within a few generations: keep going
