format: 1
name: spiral-1
description: 'Square spiral inward, clockwise (all right turns), 90 px lane, thin walls between the rings, goal at the centre: 12 turns.'
size: [690, 690]
lane_width: 90
start: {position: [75, 75], heading: 0}
goal: {position: [345, 345], radius: 30}
walls:
- [[30, 30], [660, 30]]
- [[30, 120], [570, 120]]
- [[120, 210], [480, 210]]
- [[210, 300], [390, 300]]
- [[300, 390], [390, 390]]
- [[210, 480], [480, 480]]
- [[120, 570], [570, 570]]
- [[30, 660], [660, 660]]
- [[30, 30], [30, 660]]
- [[120, 210], [120, 570]]
- [[210, 300], [210, 480]]
- [[390, 300], [390, 390]]
- [[480, 210], [480, 480]]
- [[570, 120], [570, 570]]
- [[660, 30], [660, 660]]
