# Szabo's "open area with some round obstacles": a 1 m x 1 m room (1 m^2, section 4 of the
# paper) with six round pillars of 8-14 cm diameter, gaps between them of 12 cm or more so
# the Khepera (5.7 cm) can pass everywhere.
name: open-room
description: open area, 1 m x 1 m, six round obstacles
size_m: [1.0, 1.0]
outer_wall_m: 0.02
shapes:
  - {type: circle, center: [0.26, 0.74], radius: 0.06}
  - {type: circle, center: [0.55, 0.50], radius: 0.07}
  - {type: circle, center: [0.80, 0.80], radius: 0.05}
  - {type: circle, center: [0.28, 0.27], radius: 0.05}
  - {type: circle, center: [0.77, 0.24], radius: 0.06}
  - {type: circle, center: [0.52, 0.86], radius: 0.04}
