# Open crowd (not one of the paper's four): a 14 x 10 m hall with two pillars and 3-7 people
# walking between random waypoints drawn from the seed; the robot's start and goal are
# jittered too. For behaviour-cloning demonstrations and stress tests.
name: open_crowd
title: Open crowd
description: >-
  A 14 x 10 m hall with two pillars; 3 to 7 people walk between random waypoints drawn
  per seed while the robot crosses the hall.
expected: none
timeout: 60.0
map:
  walls:
    - {segment: [-7.0, 5.0, 7.0, 5.0]}
    - {segment: [-7.0, -5.0, 7.0, -5.0]}
    - {segment: [-7.0, -5.0, -7.0, 5.0]}
    - {segment: [7.0, -5.0, 7.0, 5.0]}
  boxes:
    - {center: [-2.0, 2.0], size: [0.5, 0.5], height: 2.5}
    - {center: [2.5, -1.5], size: [0.5, 0.5], height: 2.5}
robot:
  start: [-5.5, 0.0, 0.0]
  goal: [5.5, 0.0]
  goal_tolerance: 0.3
crowd:
  count: [3, 7]
  area: [-6.3, -4.3, 6.3, 4.3]
  speed: [0.6, 1.3]
  waypoints: 4
  min_separation: 1.5
randomization:
  robot_start_jitter: [0.5, 3.0, 0.6]
  robot_goal_jitter: [0.5, 3.0]
