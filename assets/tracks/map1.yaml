format: 1
name: map1
description: A straight corridor.
size: [1000, 280]
lane_width: 80
start: {position: [60, 140], heading: 0}
goal: {position: [940, 140], radius: 30}
walls:
- [[20, 100], [980, 100]]
- [[20, 180], [980, 180]]
- [[20, 100], [20, 180]]
- [[980, 100], [980, 180]]
obstacles: []
