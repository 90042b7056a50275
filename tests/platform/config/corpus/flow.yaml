amcl: {alpha1: 0.2, do_beamskip: true}
can:
  device_ids:
    - 1
    - 2
    - 3
    - 4
