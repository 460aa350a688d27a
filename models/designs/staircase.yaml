# Four steps rising along the structure's x, each block resting on the one below; the top step
# is the one-stud block. One block of each class it uses, as a default scene has them.
# Cells are stud pitches (32 mm), levels height units (19 mm). See docs/designs.md.
name: staircase
description: four steps, 32 mm deep and 37.5 mm high
stands_at: {x: 0.62, y: 0.55, yaw: 0}
blocks:
  - {id: step-1, class: X1-Y4-Z2, at: {x: 0, y: 0, level: 0}, yaw: 0}
  - {id: step-2, class: X1-Y3-Z2, at: {x: 1, y: 0, level: 2}, yaw: 0}
  - {id: step-3, class: X1-Y2-Z2, at: {x: 2, y: 0, level: 4}, yaw: 0}
  - {id: step-4, class: X1-Y1-Z2, at: {x: 3, y: 0, level: 6}, yaw: 0}
