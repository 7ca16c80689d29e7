# Thesis test 1: one small box in an open area. The robot (TurtleBot 2 + SICK LMS100) drives
# straight past one side of the box; its path runs 1.0 m from the box's centre (0.889 m from its
# near face). The box is not in the base map: a survey must find it as a new object.
name: thesis_box
description: >-
  A 0.314 x 0.222 m box in an 8 x 6 m walled room (0.05 m map); the robot passes it at ~1 m.
seed: 1
duration: 24.0
map:
  kind: room
  size: [8.0, 6.0]
  resolution: 0.05
  wall_thickness: 0.1
objects:
  - id: box
    kind: box
    center: [4.0, 3.0]
    size: [0.314, 0.222]
    yaw: 0.0
    height: 0.5
robot:
  start: [1.0, 2.0, 0.0]
lidar:
  model: lms100
  latency: 0.0
  mount: {x: 0.0, y: 0.0, yaw: 0.0, height: 0.3}
drive:
  kind: waypoints
  waypoints: [[7.0, 2.0]]
  speed: 0.3
