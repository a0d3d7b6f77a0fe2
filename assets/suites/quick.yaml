# A small version of the paper suite: two tracks, two seeds, 20 generations, fewer settings;
# about a minute on two cores. `symnav reproduce --suite quick`; the tests run it end to end.
suite: quick
title: symnav reproduction, quick suite
seeds: 2
generations: 20
set: [sensor.backend=batched, ga.population=100]
readings:
  - id: elitism_fill
    title: elitism's children fill the population (no random newcomers)
    quote: "the selected parents + the offspring + the newly populated chromosomes"
    set: [ga.elite_children=90]
    settings: [elitism]
experiments:
  - id: exp1
    title: Symmetric against unconstrained on two tracks
    section: "§5.1"
    kinds: [symmetric, unconstrained]
    settings:
      - {name: map2, set: [track.name=map2]}
      - {name: map6, set: [track.name=map6]}
    claims:
      - quote: the symmetric network succeeds within 8 generations on all ten maps
        paper: "<= 8 generations on every map"
        rule: {test: median_at_most, kind: symmetric, value: 8}
      - quote: the symmetric network learns faster than the unconstrained one
        paper: "fewer generations on every map"
        rule: {test: faster_than, kind: symmetric, than: unconstrained}
  - id: exp2
    title: Generalisation of map6's first successful chromosome
    section: "§5.2"
    kinds: [symmetric]
    settings:
      - {name: map6, set: [track.name=map6]}
    evaluate: [map7, "generated:5"]
    claims:
      - quote: the chromosome trained on map 6 drives maps 7, 8 and 9 without a collision
        paper: "all driven to the goal"
        rule: {test: success_rate_at_least, value: 1.0, tracks: [map7]}
  - id: exp3
    title: Sensor resolution on map6
    section: "§5.3"
    kinds: [symmetric]
    settings:
      - {name: beams7, set: [sensor.beams=7]}
      - {name: beams15, set: [sensor.beams=15]}
    claims:
      - quote: 7 beams or fewer need many more generations, 15 or more learn quickly
        paper: "7 beams much slower than 15"
        rule: {test: slower_group, kind: symmetric, slow: [beams7], fast: [beams15], factor: 2}
  - id: exp6
    title: Selection schemes on map6
    section: "§5.5"
    kinds: [symmetric]
    readings: [elitism_fill]
    settings:
      - {name: elitism, set: [ga.selection=elitism]}
      - {name: roulette, set: [ga.selection=roulette]}
    claims:
      - quote: elitism needs the fewest generations of the schemes compared
        paper: "elitism fewest"
        rule: {test: fewest, kind: symmetric, setting: elitism}
