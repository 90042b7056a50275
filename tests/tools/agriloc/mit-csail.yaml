# agriloc replay on the MIT CSAIL log (../shared/data/mit-csail/), see README "replay".
# The map was built by SLAM (cells holding beam end points): NDT cells from
# surface cell centres, not occupied/free edges.
ndt:
  map_points: surface
log:
  flaser_angles: gmapping
