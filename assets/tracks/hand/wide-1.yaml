format: 1
name: wide-1
description: 'Open S-shaped corridor, 150 px lane: east, a right-hand U back west, a left-hand U east again; four obstacles 60 px deep on alternating sides, each leaving 90 px.'
size: [1340, 630]
lane_width: 150
start: {position: [110, 115], heading: 0}
goal: {position: [1220, 515], radius: 30}
walls:
- [[40, 40], [1300, 40]]
- [[40, 190], [1150, 190]]
- [[40, 240], [1150, 240]]
- [[190, 390], [1300, 390]]
- [[190, 440], [1300, 440]]
- [[40, 590], [1300, 590]]
- [[40, 40], [40, 190]]
- [[40, 240], [40, 590]]
- [[190, 390], [190, 440]]
- [[1150, 190], [1150, 240]]
- [[1300, 40], [1300, 390]]
- [[1300, 440], [1300, 590]]
obstacles:
- {x: 480, y: 40, width: 50, height: 60}
- {x: 820, y: 130, width: 50, height: 60}
- {x: 640, y: 330, width: 50, height: 60}
- {x: 880, y: 530, width: 50, height: 60}
