# A small warehouse, ~20 x 15 m on a 0.05 m map, for survey tests with people about.
#
# Base map (what a survey starts from): the outer walls with a doorway in the east wall, and
# four shelving racks (static_in_base_map: true). New to a survey: 21 loaded pallets in three
# rows with a 2 m cross-aisle at x = 10.4, two loose pallets by the south wall, and the door,
# closed until t = 60 s, then gone (open). Five people walk the aisles and a forklift shuttles
# along the cross-aisle. The robot drives a serpentine survey route through all aisles.
name: warehouse
description: >-
  20 x 15 m warehouse: walls and racks in the base map; 23 pallets and a door (opens at 60 s)
  as new objects; 5 people and a forklift moving; LMS100 at 50 Hz with 72 ms latency.
seed: 42
duration: 180.0
map:
  kind: room
  size: [20.0, 15.0]
  resolution: 0.05
  wall_thickness: 0.2
  openings:
    - {lo: [19.9, 6.9], hi: [20.3, 8.1]}     # the doorway in the east wall
objects:
  # shelving racks along the north and west walls: part of the base map
  - {id: rack-n1, kind: polygon, points: [[1.5, 13.8], [6.5, 13.8], [6.5, 14.8], [1.5, 14.8]],
     static_in_base_map: true, height: 2.5}
  - {id: rack-n2, kind: polygon, points: [[7.5, 13.8], [12.5, 13.8], [12.5, 14.8], [7.5, 14.8]],
     static_in_base_map: true, height: 2.5}
  - {id: rack-n3, kind: polygon, points: [[13.5, 13.8], [18.5, 13.8], [18.5, 14.8], [13.5, 14.8]],
     static_in_base_map: true, height: 2.5}
  - {id: rack-w, kind: polygon, points: [[0.2, 3.0], [1.2, 3.0], [1.2, 11.0], [0.2, 11.0]],
     static_in_base_map: true, height: 2.5}
  # the door in the east doorway: closed (an obstacle) until it opens at t = 60 s
  - {id: door, kind: box, center: [20.1, 7.5], size: [0.1, 1.2], present_until: 60.0,
     height: 2.0}
  # pallet rows (1.2 x 0.8 m, loaded to 1.2 m), cross-aisle between x = 9.4 and 11.4
  - {id: pallet-a1, kind: pallet, center: [4.0, 4.0], height: 1.2}
  - {id: pallet-a2, kind: pallet, center: [5.6, 4.0], height: 1.2}
  - {id: pallet-a3, kind: pallet, center: [7.2, 4.0], height: 1.2}
  - {id: pallet-a4, kind: pallet, center: [8.8, 4.0], height: 1.2}
  - {id: pallet-a5, kind: pallet, center: [12.0, 4.0], height: 1.2}
  - {id: pallet-a6, kind: pallet, center: [13.6, 4.0], height: 1.2}
  - {id: pallet-a7, kind: pallet, center: [15.2, 4.0], height: 1.2}
  - {id: pallet-b1, kind: pallet, center: [4.0, 7.5], height: 1.2}
  - {id: pallet-b2, kind: pallet, center: [5.6, 7.5], height: 1.2}
  - {id: pallet-b3, kind: pallet, center: [7.2, 7.5], height: 1.2}
  - {id: pallet-b4, kind: pallet, center: [8.8, 7.5], height: 1.2}
  - {id: pallet-b5, kind: pallet, center: [12.0, 7.5], height: 1.2}
  - {id: pallet-b6, kind: pallet, center: [13.6, 7.5], height: 1.2}
  - {id: pallet-b7, kind: pallet, center: [15.2, 7.5], height: 1.2}
  - {id: pallet-c1, kind: pallet, center: [4.0, 11.0], height: 1.2}
  - {id: pallet-c2, kind: pallet, center: [5.6, 11.0], height: 1.2}
  - {id: pallet-c3, kind: pallet, center: [7.2, 11.0], height: 1.2}
  - {id: pallet-c4, kind: pallet, center: [8.8, 11.0], height: 1.2}
  - {id: pallet-c5, kind: pallet, center: [12.0, 11.0], height: 1.2}
  - {id: pallet-c6, kind: pallet, center: [13.6, 11.0], height: 1.2}
  - {id: pallet-c7, kind: pallet, center: [15.2, 11.0], height: 1.2}
  # two loose pallets by the south wall, one turned a little
  - {id: pallet-loose1, kind: pallet, center: [6.0, 0.9], height: 1.0}
  - {id: pallet-loose2, kind: pallet, center: [7.5, 0.9], yaw: 0.3, height: 1.0}
agents:
  - {id: person-1, kind: person, path: [[3.0, 5.75], [17.0, 5.75]], speed: 1.2,
     pauses: [3.0, 2.0], mode: pingpong}
  - {id: person-2, kind: person, path: [[17.0, 9.25], [3.0, 9.25]], speed: 1.0,
     pauses: [0.0, 4.0], mode: pingpong, start_time: 5.0}
  - {id: person-3, kind: person, path: [[2.0, 12.6], [18.0, 12.6], [18.0, 2.0], [2.0, 2.0]],
     speed: 1.3, pauses: [0.0, 5.0, 0.0, 5.0], mode: loop}
  - {id: person-4, kind: person, path: [[19.5, 7.5], [16.5, 7.5], [16.5, 2.2]], speed: 0.9,
     pauses: [6.0, 0.0, 2.0], mode: pingpong, start_time: 60.0}
  - {id: person-5, kind: person, radius: 0.22, path: [[6.4, 2.6], [8.0, 2.6]], speed: 0.5,
     pauses: [8.0, 8.0], mode: pingpong}
  - {id: forklift, kind: moving_box, size: [2.5, 1.2], path: [[10.4, 1.8], [10.4, 12.6]],
     speed: 1.5, pauses: [5.0, 5.0], mode: pingpong}
robot:
  start: [2.0, 2.0, 0.0]
  odometry:
    alphas: [0.05, 0.01, 0.05, 0.01]
    # both wheels read 0.2 % long: odometry overestimates distance; unequal values would also
    # turn the odometry's heading by (right - left) / wheel_base radians per metre driven
    wheel_scale: [1.002, 1.002]
lidar:
  model: lms100
  latency: 0.072
  mount: {x: 0.0, y: 0.0, yaw: 0.0, height: 0.3}
drive:
  kind: waypoints
  speed: 0.5
  lookahead: 0.6
  waypoints: [[18.0, 2.0], [18.0, 5.75], [3.0, 5.75], [3.0, 9.25], [18.0, 9.25], [18.0, 12.6],
              [2.5, 12.6], [2.5, 2.5]]
