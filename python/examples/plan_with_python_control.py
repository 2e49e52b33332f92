"""Plan a three-tank level change with python-control's flatsys on flatbed's flat maps
(`pip install control`), and check the plan against flatbed's maps at every point."""

import numpy as np
from control import flatsys as fs

import flatbed

maps = flatbed.flat_maps("three-tank", "alpha")  # z = (x1, x3), flags of z, ż, z̈
sys = maps.to_control()
x0, u0 = maps.reverse([[0.50, 0, 0], [0.40, 0, 0]])  # at rest: pumps hold the levels
xf, uf = maps.reverse([[0.55, 0, 0], [0.45, 0, 0]])
traj = fs.point_to_point(sys, 1000.0, x0, u0, xf, uf, basis=fs.PolyFamily(6, 1000.0))
t = np.linspace(0.0, 1000.0, 11)
x, u = traj.eval(t)
for k in range(len(t)):
    print(f"t = {t[k]:6.1f} s  levels {np.round(x[:, k], 4)} m  pumps {np.round(u[:, k] * 1e6, 2)} cm³/s")
worst = max(np.abs(maps.reverse(maps.forward(x[:, k], u[:, k]))[0] - x[:, k]).max() for k in range(len(t)))
print(f"largest round-trip state error along the plan: {worst:.1e} m")
