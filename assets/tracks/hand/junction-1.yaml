format: 1
name: junction-1
description: 'One 4-way crossing, 80 px lane: dead-end arms north (2 lanes) and south (1 lane); the way on is straight ahead, then a right turn.'
size: [1080, 720]
lane_width: 80
start: {position: [80, 340], heading: 0}
goal: {position: [1000, 600], radius: 30}
walls:
- [[480, 140], [560, 140]]
- [[20, 300], [480, 300]]
- [[560, 300], [1040, 300]]
- [[20, 380], [480, 380]]
- [[560, 380], [960, 380]]
- [[480, 460], [560, 460]]
- [[960, 680], [1040, 680]]
- [[20, 300], [20, 380]]
- [[480, 140], [480, 300]]
- [[480, 380], [480, 460]]
- [[560, 140], [560, 300]]
- [[560, 380], [560, 460]]
- [[960, 380], [960, 680]]
- [[1040, 300], [1040, 680]]
