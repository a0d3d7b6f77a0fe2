format: 1
name: map5
description: 'A U-turn: two right turns in a row around an 80 px thick wall.'
size: [1000, 280]
lane_width: 80
start: {position: [60, 60], heading: 0}
goal: {position: [60, 220], radius: 30}
walls:
- [[20, 20], [980, 20], [980, 260], [20, 260], [20, 20]]
- [[20, 100], [900, 100], [900, 180], [20, 180]]
obstacles: []
