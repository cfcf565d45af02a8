# How recording.csv was made (docs/reconstruction.md): the standard hallway with two IPG
# walkers of known parameters (agents/recorded_*.yaml), positions with 1 cm noise:
#   cargo run --release --example noisy_recording -- recordings/hallway_meeting/generate.yaml 0.01 7 recordings/hallway_meeting/recording.csv
name: hallway_meeting_generate
description: the recorded meeting, a slow cautious walker (left) and a fast bold one (right)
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
    profile: recorded_slow
    start: {position: [-5.5, 0.0]}
    goal: {position: [5.5, 0.0]}
  - name: right
    profile: recorded_fast
    start: {position: [5.5, 0.0]}
    goal: {position: [-5.5, 0.0]}
