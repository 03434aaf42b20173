# An office floor (the paper's "office-like room" from the Artificial Life Creators Contest,
# skeleton in Fig. 5): 1.5 m x 1.5 m (2.25 m^2). A 25 cm corridor runs across; three rooms
# above it and two below open onto it through 16 cm doors; the two right-hand upper rooms
# are also joined by a door (a loop). Desks and a round table furnish the rooms.
name: office
description: office, 1.5 m x 1.5 m, corridor, 5 rooms with 16 cm doors, furniture
size_m: [1.5, 1.5]
outer_wall_m: 0.02
wall_m: 0.015
shapes:
  # corridor's upper wall y = 0.85 with doors at x 0.17-0.33, 0.67-0.83, 1.17-1.33
  - {type: wall, points: [[0.0, 0.85], [0.17, 0.85]]}
  - {type: wall, points: [[0.33, 0.85], [0.67, 0.85]]}
  - {type: wall, points: [[0.83, 0.85], [1.17, 0.85]]}
  - {type: wall, points: [[1.33, 0.85], [1.5, 0.85]]}
  # upper rooms' partitions; door between the middle and right rooms at y 1.12-1.28
  - {type: wall, points: [[0.5, 0.85], [0.5, 1.5]]}
  - {type: wall, points: [[1.0, 0.85], [1.0, 1.12]]}
  - {type: wall, points: [[1.0, 1.28], [1.0, 1.5]]}
  # corridor's lower wall y = 0.6 with doors at x 0.52-0.68 and 1.07-1.23
  - {type: wall, points: [[0.0, 0.6], [0.52, 0.6]]}
  - {type: wall, points: [[0.68, 0.6], [1.07, 0.6]]}
  - {type: wall, points: [[1.23, 0.6], [1.5, 0.6]]}
  # lower rooms' partition
  - {type: wall, points: [[0.85, 0.0], [0.85, 0.6]]}
  # furniture flush against the walls (no slit behind it that the body cannot reach),
  # and a round meeting table in the lower-left room
  - {type: box, min: [0.0, 1.34], max: [0.28, 1.5]}
  - {type: box, min: [0.62, 1.38], max: [0.88, 1.5]}
  - {type: box, min: [1.36, 0.98], max: [1.5, 1.30]}
  - {type: circle, center: [0.40, 0.28], radius: 0.09}
  - {type: box, min: [1.18, 0.0], max: [1.5, 0.12]}
  - {type: box, min: [0.0, 0.0], max: [0.12, 0.18]}
