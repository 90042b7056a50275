# agriloc pose state (written atomically by agrilocd)
version: 1
stamp_ns: 1700000000123456789
written_wall_ns: 1700000000200000000
x: 12.5
y: -3.25
yaw: 1.5707963
cov: [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.002]
checksum: 00000000
