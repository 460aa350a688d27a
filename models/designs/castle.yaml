# Two towers joined by a bridge over a gap, a wall in front of them, three courses high.
# Cells are stud pitches (32 mm) in the structure frame; levels are height units (19 mm): a Z2
# block spans two. See docs/designs.md.
name: castle
description: two towers of two blocks, a bridge resting on both over a two-cell gap, crowns, a front wall
stands_at: {x: 0.20, y: 0.50, yaw: 0}
blocks:
  # first course (level 0)
  - {id: tower-a-1, class: X1-Y2-Z2, at: {x: 0, y: 0, level: 0}, yaw: 1}
  - {id: tower-b-1, class: X1-Y2-Z2, at: {x: 3, y: 0, level: 0}, yaw: 1}
  - {id: wall-1, class: X1-Y4-Z2, at: {x: 0, y: 2, level: 0}, yaw: 0}
  # second course (level 2)
  - {id: tower-a-2, class: X1-Y2-Z2, at: {x: 0, y: 0, level: 2}, yaw: 1}
  - {id: tower-b-2, class: X1-Y2-Z2, at: {x: 3, y: 0, level: 2}, yaw: 1}
  - {id: wall-2-left, class: X1-Y1-Z2, at: {x: 0, y: 2, level: 2}, yaw: 0}
  - {id: wall-2-middle, class: X1-Y2-Z2, at: {x: 1, y: 2, level: 2}, yaw: 0}
  - {id: wall-2-right, class: X1-Y1-Z2, at: {x: 3, y: 2, level: 2}, yaw: 0}
  # third course (level 4): the bridge rests on both towers, over the cells x 1..2
  - {id: bridge, class: X1-Y4-Z2, at: {x: 0, y: 0, level: 4}, yaw: 0}
  - {id: crown-a, class: X1-Y1-Z2, at: {x: 0, y: 1, level: 4}, yaw: 0}
  - {id: crown-b, class: X1-Y1-Z2, at: {x: 3, y: 1, level: 4}, yaw: 0}
  - {id: gate-top, class: X1-Y2-Z2-TWINFILLET, at: {x: 1, y: 2, level: 4}, yaw: 0}
