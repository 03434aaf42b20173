# The eight-arm radial maze of Olton's rat experiments (Csanyi 1994; the paper's Fig. 1):
# an octagonal central platform with eight equal arms, everything else solid. Interior
# 1.5 m x 1.5 m (2.25 m^2); arms 24 cm wide (4 Khepera diameters), 41 cm long from the
# platform's edge, ending 2 cm short of the outer wall. Free area ~1.13 m^2, close to the
# paper's 11 600-cell cost matrix for this arena.
name: radial-maze
description: radial maze, 1.5 m x 1.5 m, octagonal hub with 8 arms
size_m: [1.5, 1.5]
outer_wall_m: 0.02
solid: true
shapes:
  # hub: inradius 0.32 m (side 0.265 m > arm width, so the walls between arms end blunt)
  - {type: regular_polygon, center: [0.75, 0.75], radius: 0.3464, sides: 8, angle_deg: 22.5, carve: true}
  # arms: centre 0.51 m from the middle, length 0.44 m (0.29 .. 0.73 m), width 0.24 m
  - {type: rect, center: [1.26, 0.75], size: [0.44, 0.24], angle_deg: 0, carve: true}
  - {type: rect, center: [1.1106, 1.1106], size: [0.44, 0.24], angle_deg: 45, carve: true}
  - {type: rect, center: [0.75, 1.26], size: [0.44, 0.24], angle_deg: 90, carve: true}
  - {type: rect, center: [0.3894, 1.1106], size: [0.44, 0.24], angle_deg: 135, carve: true}
  - {type: rect, center: [0.24, 0.75], size: [0.44, 0.24], angle_deg: 180, carve: true}
  - {type: rect, center: [0.3894, 0.3894], size: [0.44, 0.24], angle_deg: 225, carve: true}
  - {type: rect, center: [0.75, 0.24], size: [0.44, 0.24], angle_deg: 270, carve: true}
  - {type: rect, center: [1.1106, 0.3894], size: [0.44, 0.24], angle_deg: 315, carve: true}
