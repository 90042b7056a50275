# agriloc replay on the MIT CSAIL log (../shared/data/mit-csail/), see README "replay".
# The map needs no setting of its own: NDT measures where its surfaces lie
# (ndt.map_points auto, see docs/estimator.md).
log:
  flaser_angles: gmapping
