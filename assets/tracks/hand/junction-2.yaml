format: 1
name: junction-2
description: 'One 4-way crossing, 100 px lane, approached heading north: dead ends straight on (1.5 lanes) and right (2.5 lanes); the way on is left, then a right turn.'
size: [1120, 940]
lane_width: 100
start: {position: [750, 840], heading: -90}
goal: {position: [150, 110], radius: 30}
walls:
- [[100, 50], [200, 50]]
- [[700, 300], [800, 300]]
- [[200, 450], [700, 450]]
- [[800, 450], [1050, 450]]
- [[100, 550], [700, 550]]
- [[800, 550], [1050, 550]]
- [[700, 930], [800, 930]]
- [[100, 50], [100, 550]]
- [[200, 50], [200, 450]]
- [[700, 300], [700, 450]]
- [[700, 550], [700, 930]]
- [[800, 300], [800, 450]]
- [[800, 550], [800, 930]]
- [[1050, 450], [1050, 550]]
