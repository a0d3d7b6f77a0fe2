# The all-terrain recipe measured (docs/generalisation.md, "An all-terrain driver"): one run of
# `symnav train --config all-terrain --seed S` per seed, each run's best then driven on held-out
# families the generator makes (generator seeds from 2**32 on, which training never draws), on
# map1-map9 and on the hand-made set `hand`. `symnav reproduce --suite all-terrain`.
suite: all-terrain
title: "symnav: the all-terrain driver on tracks it never saw"
seeds: 3
config: all-terrain
experiments:
  - id: all_terrain
    title: One driver for the generator's whole range, on held-out tracks
    section: "beyond the paper"
    kinds: [symmetric]
    settings:
      - {name: recipe}
    evaluate:
      - "generated:100"
      - "generated:100,lane_widths=69-72"
      - "generated:100,lane_widths=110-150"
      - "generated:100,steps=2"
      - "generated:100,branches=2"
      - "generated:100,both_sides"
      - map1
      - map2
      - map3
      - map4
      - map5
      - map6
      - map7
      - map8
      - map9
      - hand
    claims:  # each a target of every seed's driver (each_run), as the recipe asks
      - quote: the driver reaches the goal on 95 % of held-out tracks like its training's
        paper: ">= 0.95 of generated:100 (80 px lanes)"
        rule: {test: success_rate_at_least, each_run: true, value: 0.95, tracks: ["generated:100"]}
      - quote: on 95 % of held-out narrow lanes (69-72 px)
        paper: ">= 0.95"
        rule: {test: success_rate_at_least, each_run: true, value: 0.95, tracks: ["generated:100,lane_widths=69-72"]}
      - quote: on 95 % of held-out wide lanes (110-150 px)
        paper: ">= 0.95"
        rule: {test: success_rate_at_least, each_run: true, value: 0.95, tracks: ["generated:100,lane_widths=110-150"]}
      - quote: on 95 % of held-out tracks with steps
        paper: ">= 0.95"
        rule: {test: success_rate_at_least, each_run: true, value: 0.95, tracks: ["generated:100,steps=2"]}
      - quote: on 95 % of held-out tracks with dead-end branches
        paper: ">= 0.95"
        rule: {test: success_rate_at_least, each_run: true, value: 0.95, tracks: ["generated:100,branches=2"]}
      - quote: on 95 % of held-out tracks with obstacles on both walls
        paper: ">= 0.95"
        rule: {test: success_rate_at_least, each_run: true, value: 0.95, tracks: ["generated:100,both_sides"]}
      - quote: on every one of map1-map9
        paper: "all driven to the goal"
        rule: {test: success_rate_at_least, each_run: true, value: 1.0,
               tracks: [map1, map2, map3, map4, map5, map6, map7, map8, map9]}
      - quote: on 95 % of the hand-made tracks (hooks, staircases, spirals, junctions)
        paper: ">= 0.95 (12 tracks: all of them)"
        rule: {test: success_rate_at_least, each_run: true, value: 0.95, tracks: [hand]}
