format: 1
name: map2
description: One right turn.
size: [1000, 760]
lane_width: 80
start: {position: [60, 140], heading: 0}
goal: {position: [780, 620], radius: 30}
walls:
- [[20, 100], [820, 100]]
- [[20, 180], [740, 180]]
- [[740, 660], [820, 660]]
- [[20, 100], [20, 180]]
- [[740, 180], [740, 660]]
- [[820, 100], [820, 660]]
obstacles: []
