# The map and agents for fitting recording.csv with orca agents (docs/reconstruction.md):
#   ipgsim fit recordings/hallway_meeting/recording.csv --scene recordings/hallway_meeting/orca.yaml --params ...
name: hallway_meeting_orca
description: the recorded hallway meeting, both walkers as orca pedestrians to be fitted
dt: 0.1                 # s
max_steps: 600
seed: 0
on_collision: stop
boundary: {min: [-7.0, -2.5], max: [7.0, 2.5]}
obstacles:
  - {shape: rectangle, name: wall_north, center: [0.0, 1.55], size: [2.0, 1.9]}
  - {shape: rectangle, name: wall_south, center: [0.0, -1.55], size: [2.0, 1.9]}
zones:
  west: {min: [-7.0, -2.5], max: [-3.5, 2.5]}
  east: {min: [3.5, -2.5], max: [7.0, 2.5]}
agents:
  - name: left
    profile: pedestrian_orca
    start: {position: [-5.5, 0.0]}
    goal: {position: [5.5, 0.0]}
  - name: right
    profile: pedestrian_orca
    start: {position: [5.5, 0.0]}
    goal: {position: [-5.5, 0.0]}
