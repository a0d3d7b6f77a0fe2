# The paper's six experiment families (docs/method.md, "The paper's experiments"), ten seeds,
# the paper's settings, at most 100 generations a run. `symnav reproduce --suite paper`.
# Where the paper is ambiguous, each plausible reading is named below and run by the
# experiments it bears on (docs/method.md, "Readings"); `--readings default` runs the suite's
# own settings alone.
suite: paper
title: symnav reproduction of the paper's experiments
seeds: 10
generations: 100
set: [sensor.backend=batched]
readings:
  - id: straight_distance
    title: the fitness distance measured from the start in a straight line
    quote: "distance is measured from the track's starting point"
    literal: true
    set: [episode.progress=straight]
  - id: biased_baseline
    title: the unconstrained baseline with a bias on every neuron (the predecessor's network)
    quote: "the conventional unconstrained network model (ANN)"
    literal: true
    set: [network.bias=true]
    kinds: [unconstrained]
  - id: radar_zero_mean
    title: the medium radar's noise as a factor, r * N(0, 0.15), like the other two noisy sensors
    quote: "N(0, 0.15), which means that for this sensor, the noise can result in range points wrongly sensed at zero distance"
    literal: true
    set: [sensor.noise_form=factor, sensor.noise_mean=0]
    settings: [radar_medium]
  - id: one_draw_success
    title: a noisy sensor's success decided by the best car's one training draw
    quote: "a winning chromosome that can be used for map navigation"
    set: [run.success_noise_seeds=0]
    settings: [lidar, radar_long, radar_medium, lidar10, lidar15, lidar25, lidar40]
  - id: elitism_fill
    title: elitism's children fill the population (190 children, no random newcomers)
    quote: "the selected parents + the offspring + the newly populated chromosomes"
    set: [ga.elite_children=190]
    settings: [elitism]
  - id: basic_sensor_selection
    title: the selection schemes compared with the basic sensor, 25 beams
    quote: "using the pseudo camera range sensor"
    set: [sensor.model=basic, sensor.beams=25]
experiments:
  - id: exp1
    title: Symmetric against unconstrained on the ten built-in tracks
    section: "§5.1"
    kinds: [symmetric, unconstrained]
    readings: [straight_distance, biased_baseline]
    settings:
      - {name: map1, set: [track.name=map1]}
      - {name: map2, set: [track.name=map2]}
      - {name: map3, set: [track.name=map3]}
      - {name: map4, set: [track.name=map4]}
      - {name: map5, set: [track.name=map5]}
      - {name: map6, set: [track.name=map6]}
      - {name: map7, set: [track.name=map7]}
      - {name: map8, set: [track.name=map8]}
      - {name: map9, set: [track.name=map9]}
      - {name: map10, set: [track.name=map10]}
    claims:
      - quote: the symmetric network succeeds within 8 generations on all ten maps
        paper: "<= 8 generations on every map"
        rule: {test: median_at_most, kind: symmetric, value: 8}
      - quote: the symmetric network usually succeeds in under 5 generations
        paper: "< 5 on most maps"
        rule: {test: median_at_most, kind: symmetric, value: 4, at_least: 6}
      - quote: the unconstrained network needs over 40 generations
        paper: "> 40 generations"
        rule: {test: median_above, kind: unconstrained, value: 40}
      - quote: the unconstrained network does not solve maps 7, 8 and 9 within 100 generations
        paper: "no success on map7-map9 in 100"
        rule: {test: never_succeeds, kind: unconstrained, settings: [map7, map8, map9]}
      - quote: the symmetric network learns faster than the unconstrained one
        paper: "fewer generations on every map"
        rule: {test: faster_than, kind: symmetric, than: unconstrained}
  - id: exp2
    title: Generalisation of map6's first successful chromosome
    section: "§5.2"
    kinds: [symmetric]
    settings:
      - {name: map6, set: [track.name=map6]}
    evaluate: [map7, map8, map9, "generated:100"]
    claims:
      - quote: the chromosome trained on map 6 drives maps 7, 8 and 9 without a collision
        paper: "all three driven to the goal"
        rule: {test: success_rate_at_least, value: 1.0, tracks: [map7, map8, map9]}
      - quote: the chromosome trained on map 6 drives randomly generated tracks
        paper: "randomly generated tracks driven"
        rule: {test: success_rate_at_least, value: 1.0, tracks: ["generated:100"]}
  - id: exp3
    title: Sensor resolution on map6
    section: "§5.3"
    kinds: [symmetric]
    settings:
      - {name: beams5, set: [sensor.beams=5]}
      - {name: beams7, set: [sensor.beams=7]}
      - {name: beams10, set: [sensor.beams=10]}
      - {name: beams15, set: [sensor.beams=15]}
      - {name: beams20, set: [sensor.beams=20]}
    claims:
      - quote: 7 beams or fewer need many more generations, 15 or more learn quickly
        paper: "5 and 7 beams much slower than 15 and 20"
        rule: {test: slower_group, kind: symmetric, slow: [beams5, beams7], fast: [beams15, beams20], factor: 2}
  - id: exp4
    title: Sensor models with 15 beams on map6
    section: "§5.4"
    kinds: [symmetric, unconstrained]
    readings: [biased_baseline, radar_zero_mean, one_draw_success]
    settings:
      - {name: basic, set: [sensor.model=basic, sensor.beams=15]}
      - {name: camera, set: [sensor.model=camera, sensor.beams=15]}
      - {name: lidar, set: [sensor.model=lidar, sensor.beams=15]}
      - {name: radar_long, set: [sensor.model=radar_long, sensor.beams=15]}
      - {name: radar_medium, set: [sensor.model=radar_medium, sensor.beams=15]}
    claims:
      - quote: basic and camera converge fastest, lidar more slowly, neither radar at all
        paper: "basic, camera < lidar; radars never"
        rule:
          test: all_of
          rules:
            - {test: slower_group, kind: symmetric, slow: [lidar], fast: [basic, camera], factor: 1}
            - {test: never_succeeds, kind: symmetric, settings: [radar_long, radar_medium]}
      - quote: the unconstrained network is slower than the symmetric one with every sensor
        paper: "slower with every sensor"
        rule: {test: faster_than, kind: symmetric, than: unconstrained, settings: [basic, camera, lidar]}
  - id: exp5
    title: LIDAR point-cloud size on map6
    section: "§5.4"
    kinds: [symmetric]
    readings: [one_draw_success]
    settings:
      - {name: lidar10, set: [sensor.model=lidar, sensor.beams=10]}
      - {name: lidar15, set: [sensor.model=lidar, sensor.beams=15]}
      - {name: lidar25, set: [sensor.model=lidar, sensor.beams=25]}
      - {name: lidar40, set: [sensor.model=lidar, sensor.beams=40]}
    claims:
      - quote: a larger lidar point cloud overcomes the noise
        paper: "fewer generations with more points"
        rule: {test: decreasing, kind: symmetric, settings: [lidar10, lidar15, lidar25, lidar40]}
  - id: exp6
    title: Selection schemes on map6, camera sensor with 25 beams
    section: "§5.5"
    kinds: [symmetric]
    set: [sensor.model=camera, sensor.beams=25]
    readings: [elitism_fill, basic_sensor_selection]
    settings:
      - {name: tournament, set: [ga.selection=tournament]}
      - {name: top_random, set: [ga.selection=top_random]}
      - {name: elitism, set: [ga.selection=elitism]}
      - {name: roulette, set: [ga.selection=roulette]}
    claims:
      - quote: elitism needs the fewest generations of the three schemes compared (§5's tournament is shown beside them, not judged)
        paper: "elitism fewest of tournament approach, elitism, roulette"
        rule: {test: fewest, kind: symmetric, setting: elitism, among: [top_random, elitism, roulette]}
