# A straight wall, three courses in running bond (each joint covered by the course above).
# Cells are stud pitches (32 mm), levels height units (19 mm). See docs/designs.md.
name: wall
description: three courses of eight studs, in running bond
stands_at: {x: 0.30, y: 0.60, yaw: 0}
blocks:
  - {id: course-1-left, class: X1-Y4-Z2, at: {x: 0, y: 0, level: 0}, yaw: 0}
  - {id: course-1-right, class: X1-Y4-Z2, at: {x: 4, y: 0, level: 0}, yaw: 0}
  - {id: course-2-left, class: X1-Y2-Z2, at: {x: 0, y: 0, level: 2}, yaw: 0}
  - {id: course-2-middle, class: X1-Y4-Z2, at: {x: 2, y: 0, level: 2}, yaw: 0}
  - {id: course-2-right, class: X1-Y2-Z2, at: {x: 6, y: 0, level: 2}, yaw: 0}
  - {id: course-3-left, class: X1-Y3-Z2, at: {x: 0, y: 0, level: 4}, yaw: 0}
  - {id: course-3-middle, class: X1-Y2-Z2, at: {x: 3, y: 0, level: 4}, yaw: 0}
  - {id: course-3-right, class: X1-Y3-Z2, at: {x: 5, y: 0, level: 4}, yaw: 0}
