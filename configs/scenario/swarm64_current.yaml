# swarm64 under the ocean current of `current`: a constant northward drift of 150 per step plus a
# shear that grows with the distance east of the base (100 per step per comm range east: 300 at the
# swarm's farthest tasks when n = 64).
extends: swarm64
current:
  velocity: [0.0, 150.0]
  gradient: [[0.0, 0.0], [100.0, 0.0]]
