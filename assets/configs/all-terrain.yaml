# One driver for the generator's whole range (docs/generalisation.md, "An all-terrain driver"):
#   symnav train --config all-terrain --seed S
track:
  names:
    - generated:4,lane_widths=69-150
    - generated:3,lane_widths=69-80
    - generated:3,lane_widths=69-150,steps=2
    - generated:3,lane_widths=69-150,branches=2
    - generated:3,lane_widths=69-150,both_sides
  resample_every: 5
sensor:
  goal_bearing: true
  bearing: route
  bearing_gain: 8
  backend: batched
ga:
  population: 100
run:
  generations: 40
  stop_on_success: false
