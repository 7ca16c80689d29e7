# Thesis test 3: the box and the cylinder of tests 1 and 2 together, 1 m apart along the robot's
# path. The robot passes both on one side, its path 1.0 m from their centres. Neither is in the
# base map.
name: thesis_both
description: >-
  The 0.314 x 0.222 m box and the r = 0.128 m cylinder side by side in an 8 x 6 m walled room
  (0.05 m map); the robot passes both at ~1 m.
seed: 3
duration: 24.0
map:
  kind: room
  size: [8.0, 6.0]
  resolution: 0.05
  wall_thickness: 0.1
objects:
  - id: box
    kind: box
    center: [3.5, 3.0]
    size: [0.314, 0.222]
    yaw: 0.0
    height: 0.5
  - id: cylinder
    kind: cylinder
    center: [4.5, 3.0]
    radius: 0.128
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
