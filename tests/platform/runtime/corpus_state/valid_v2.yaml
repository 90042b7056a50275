# agriloc pose state (written atomically by agrilocd)
version: 2
stamp_ns: 1700000000123456789
good_wall_ns: 1700000000150000000
written_wall_ns: 1700000000200000000
map_hash: 0123456789abcdef
x: 12.5
y: -3.25
yaw: 1.5707963
cov: [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.002]
checksum: 00000000
