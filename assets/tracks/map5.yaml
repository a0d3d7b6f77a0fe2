format: 1
name: map5
description: A U-turn around a thin wall, in a 160 x 160 px turning area.
size: [1000, 200]
lane_width: 80
start: {position: [60, 60], heading: 0}
goal: {position: [60, 140], radius: 30}
walls:
- [[20, 20], [980, 20]]
- [[20, 100], [820, 100]]
- [[20, 180], [980, 180]]
- [[20, 20], [20, 180]]
- [[980, 20], [980, 180]]
obstacles: []
