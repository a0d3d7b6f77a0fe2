format: 1
name: hook-1
description: 'Hook: a straight east, then two right turns close together (1.5 lanes apart) back west past a 40 px wall.'
size: [1040, 300]
lane_width: 80
start: {position: [100, 100], heading: 0}
goal: {position: [360, 220], radius: 30}
walls:
- [[20, 60], [1000, 60]]
- [[20, 140], [920, 140]]
- [[300, 180], [920, 180]]
- [[300, 260], [1000, 260]]
- [[20, 60], [20, 140]]
- [[300, 180], [300, 260]]
- [[920, 140], [920, 180]]
- [[1000, 60], [1000, 260]]
