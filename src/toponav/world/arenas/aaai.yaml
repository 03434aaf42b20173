# An office building in the spirit of the 1994 AAAI mobile robot competition arena (the
# paper's Fig. 2; Thrun 1998). No plan of the original survives, so this one is drawn
# after its description: rooms along the outer walls and around a central block, joined by
# a ring of 18-20 cm corridors. 1.5 m x 1.233 m = 1.85 m^2 like the paper's arena.
name: aaai
description: AAAI-94-style office building, 1.5 m x 1.233 m, 9 rooms on a corridor ring
size_m: [1.5, 1.233]
outer_wall_m: 0.02
wall_m: 0.015
shapes:
  # top row of four rooms (y 0.93 .. 1.233), doors 15 cm onto the upper corridor
  - {type: wall, points: [[0.0, 0.93], [0.11, 0.93]]}
  - {type: wall, points: [[0.26, 0.93], [0.49, 0.93]]}
  - {type: wall, points: [[0.64, 0.93], [0.86, 0.93]]}
  - {type: wall, points: [[1.01, 0.93], [1.24, 0.93]]}
  - {type: wall, points: [[1.39, 0.93], [1.5, 0.93]]}
  - {type: wall, points: [[0.375, 0.93], [0.375, 1.233]]}
  - {type: wall, points: [[0.75, 0.93], [0.75, 1.233]]}
  - {type: wall, points: [[1.125, 0.93], [1.125, 1.233]]}
  # central block (x 0.2 .. 1.3, y 0.45 .. 0.75): two rooms, doors top and bottom
  - {type: wall, points: [[0.2, 0.45], [0.2, 0.75], [0.38, 0.75]]}
  - {type: wall, points: [[0.53, 0.75], [1.3, 0.75], [1.3, 0.45], [1.12, 0.45]]}
  - {type: wall, points: [[0.97, 0.45], [0.2, 0.45]]}
  - {type: wall, points: [[0.75, 0.45], [0.75, 0.75]]}
  # bottom row of three rooms (y 0 .. 0.27), doors onto the lower corridor
  - {type: wall, points: [[0.0, 0.27], [0.18, 0.27]]}
  - {type: wall, points: [[0.33, 0.27], [0.68, 0.27]]}
  - {type: wall, points: [[0.83, 0.27], [1.18, 0.27]]}
  - {type: wall, points: [[1.33, 0.27], [1.5, 0.27]]}
  - {type: wall, points: [[0.5, 0.0], [0.5, 0.27]]}
  - {type: wall, points: [[1.0, 0.0], [1.0, 0.27]]}
  # a pillar in the left room of the central block, and cabinets in two corner rooms.
  # (A pillar in the lower corridor left two 57.5 mm gaps for the 57 mm Khepera body, so
  # the bottom-centre room was reachable only with 0.5 mm to spare: not a fair arena.)
  - {type: circle, center: [0.47, 0.60], radius: 0.03}
  - {type: box, min: [0.0, 1.11], max: [0.16, 1.233]}
  - {type: box, min: [1.36, 0.0], max: [1.5, 0.11]}
