# Thesis test 2: one cylinder (radius 0.128 m) in an open area. The robot drives straight past
# one side of it; its path runs 1.0 m from the cylinder's centre (0.872 m from its surface).
# The cylinder is not in the base map: a survey must find it as a new object.
name: thesis_cylinder
description: >-
  A cylinder of radius 0.128 m in an 8 x 6 m walled room (0.05 m map); the robot passes it at ~1 m.
seed: 2
duration: 24.0
map:
  kind: room
  size: [8.0, 6.0]
  resolution: 0.05
  wall_thickness: 0.1
objects:
  - id: cylinder
    kind: cylinder
    center: [4.0, 3.0]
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
