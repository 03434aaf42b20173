# A tiny world for fast experiment tests: two rooms of 0.2 m x 0.3 m joined by a 10 cm door.
# Small enough (42 x 32 cells at 1 cm) that a whole exploration takes a fraction of a second.
name: tiny-two-rooms
description: two rooms 0.2 m x 0.3 m with a 10 cm door, for tests
size_m: [0.4, 0.3]
outer_wall_m: 0.01
wall_m: 0.01
shapes:
  - {type: wall, points: [[0.2, 0.0], [0.2, 0.15]]}
  - {type: wall, points: [[0.2, 0.25], [0.2, 0.3]]}
