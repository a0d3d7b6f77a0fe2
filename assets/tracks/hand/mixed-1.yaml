format: 1
name: mixed-1
description: 'Lane width changing along the track: 120 px, narrowing to 75 px, a right then a left turn, then 100 px; three obstacles against the side walls, each leaving 75 px.'
size: [1340, 620]
lane_width: 100
start: {position: [100, 120], heading: 0}
goal: {position: [1240, 510], radius: 30}
walls:
- [[40, 60], [800, 60]]
- [[600, 135], [725, 135]]
- [[40, 180], [600, 180]]
- [[800, 460], [1300, 460]]
- [[725, 560], [1300, 560]]
- [[40, 60], [40, 180]]
- [[600, 135], [600, 180]]
- [[725, 135], [725, 560]]
- [[800, 60], [800, 460]]
- [[1300, 460], [1300, 560]]
obstacles:
- {x: 260, y: 60, width: 40, height: 45}
- {x: 420, y: 135, width: 40, height: 45}
- {x: 980, y: 460, width: 40, height: 25}
