# A maze of corridors (the paper's "maze", Fig. 3/4): 8 x 8 cells of 18.75 cm in a
# 1.5 m x 1.5 m box (2.25 m^2), 1.5 cm walls, so corridors are 17 cm wide: three Khepera
# diameters (>= 2.5 asked). Drawn from a depth-first perfect maze with five extra openings,
# so several loops exist and every cell is reachable.
name: maze
description: maze, 1.5 m x 1.5 m, 8 x 8 cells of 18.75 cm, corridors with loops
size_m: [1.5, 1.5]
outer_wall_m: 0.02
wall_m: 0.015
shapes:
  - type: maze
    origin: [0.0, 0.0]
    cell_m: 0.1875
    text: |
      o---o---o---o---o---o---o---o---o
      |           |       |           |
      o---o---o   o---o   o   o---o   o
      |       |       |               |
      o   o   o   o   o   o---o   o   o
      |   |   |       |           |   |
      o   o   o   o---o   o---o---o   o
      |       |   |               |   |
      o   o---o   o---o---o   o   o---o
      |           |       |   |       |
      o   o---o---o   o   o---o---o   o
      |   |           |               |
      o   o---o   o---o---o---o---o   o
      |           |   |           |   |
      o---o   o   o   o   o---o   o   o
      |           |           |       |
      o---o---o---o---o---o---o---o---o
