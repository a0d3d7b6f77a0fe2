format: 1
name: map10-tight
description: 'The original map10, a stress track outside the ten built-in test tracks: slaloms past 35
  px deep obstacles and two gates 40 px wide, gaps that break the clearance rule.'
size: [1160, 760]
lane_width: 80
start: {position: [60, 620], heading: 0}
goal: {position: [300, 300], radius: 30}
walls:
- [[260, 100], [980, 100]]
- [[340, 180], [900, 180]]
- [[260, 340], [340, 340]]
- [[500, 340], [900, 340]]
- [[580, 420], [980, 420]]
- [[20, 580], [500, 580]]
- [[20, 660], [580, 660]]
- [[20, 580], [20, 660]]
- [[260, 100], [260, 340]]
- [[340, 180], [340, 340]]
- [[500, 340], [500, 580]]
- [[580, 420], [580, 660]]
- [[900, 180], [900, 340]]
- [[980, 100], [980, 420]]
obstacles:
- {x: 205, y: 580, width: 30, height: 35}
- {x: 365, y: 625, width: 30, height: 35}
- {x: 500, y: 445, width: 20, height: 30}
- {x: 560, y: 445, width: 20, height: 30}
- {x: 685, y: 340, width: 30, height: 35}
- {x: 845, y: 385, width: 30, height: 35}
- {x: 900, y: 205, width: 35, height: 30}
- {x: 765, y: 145, width: 30, height: 35}
- {x: 605, y: 100, width: 30, height: 35}
- {x: 445, y: 145, width: 30, height: 35}
- {x: 260, y: 205, width: 20, height: 30}
- {x: 320, y: 205, width: 20, height: 30}
