format: 1
name: map3
description: One left turn, then one right turn.
size: [1000, 760]
lane_width: 80
start: {position: [60, 620], heading: 0}
goal: {position: [940, 140], radius: 30}
walls:
- [[420, 100], [980, 100]]
- [[500, 180], [980, 180]]
- [[20, 580], [420, 580]]
- [[20, 660], [500, 660]]
- [[20, 580], [20, 660]]
- [[420, 100], [420, 580]]
- [[500, 180], [500, 660]]
- [[980, 100], [980, 180]]
obstacles: []
