format: 1
name: map10
description: Slaloms and gates between turns both ways, obstacles placed by the generator's rules.
size: [1160, 760]
lane_width: 80
start: {position: [60, 620], heading: 0}
goal: {position: [780, 140], radius: 30}
walls:
- [[260, 100], [820, 100]]
- [[340, 180], [820, 180]]
- [[340, 340], [900, 340]]
- [[260, 420], [820, 420]]
- [[20, 580], [820, 580]]
- [[20, 660], [900, 660]]
- [[20, 580], [20, 660]]
- [[260, 100], [260, 420]]
- [[340, 180], [340, 340]]
- [[820, 100], [820, 180]]
- [[820, 420], [820, 580]]
- [[900, 340], [900, 660]]
obstacles:
- {x: 205, y: 580, width: 30, height: 25}
- {x: 365, y: 635, width: 30, height: 25}
- {x: 525, y: 580, width: 30, height: 25}
- {x: 685, y: 635, width: 30, height: 25}
- {x: 685, y: 340, width: 30, height: 12}
- {x: 685, y: 407, width: 30, height: 13}
- {x: 525, y: 340, width: 30, height: 25}
- {x: 445, y: 155, width: 30, height: 25}
- {x: 605, y: 100, width: 30, height: 12}
- {x: 605, y: 167, width: 30, height: 13}
