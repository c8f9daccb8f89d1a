"""Writes the test grids of this folder (Mitsuba's .vol format, version 3,
float32, one channel; values indexed [z, y, x], x fastest in the file):

  terrain.vol  12 x 12 x 8: f = z - h(x, y), a gentle height field
               h = 0.5 + 0.05 sin(2 pi x) cos(2 pi y) (not a distance: its
               gradient's length varies, as an optimised grid's does),
               between the grid planes z = 3/7 and 4/7
  torus.vol    20 x 20 x 20: the exact signed distance of a torus (radii
               0.28 and 0.12 about the grid's centre, axis z)
  octahedron.vol  5 x 5 x 5: |x - 1/2| + |y - 1/2| + |z - 1/2| - 0.35, affine
               in every voxel (the grid planes hold its kinks), so its
               surface is flat in each voxel: no contour inside a voxel,
               every silhouette a crease on a voxel face
  saddle.vol   6 x 6 x 3: f = 0.14 - x y, trilinear everywhere (no crease
               inside the grid): a hyperbolic cylinder along z, whose
               silhouettes inside the grid are contours

    python3 tests/data/sdf/make_grids.py
"""
import os
import struct

import numpy as np


def write_vol(path, f):
    nz, ny, nx = f.shape
    with open(path, "wb") as out:
        out.write(b"VOL" + bytes([3]))
        out.write(struct.pack("<iiiii", 1, nx, ny, nz, 1))
        out.write(struct.pack("<6f", 0, 0, 0, 1, 1, 1))
        out.write(np.ascontiguousarray(f, dtype="<f4").tobytes())


def points(nx, ny, nz):
    z, y, x = np.meshgrid(np.linspace(0, 1, nz), np.linspace(0, 1, ny), np.linspace(0, 1, nx), indexing="ij")
    return x, y, z


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    x, y, z = points(12, 12, 8)
    write_vol(os.path.join(here, "terrain.vol"), z - (0.5 + 0.05 * np.sin(2 * np.pi * x) * np.cos(2 * np.pi * y)))
    x, y, z = points(20, 20, 20)
    q = np.sqrt((x - 0.5) ** 2 + (y - 0.5) ** 2) - 0.28
    write_vol(os.path.join(here, "torus.vol"), np.sqrt(q * q + (z - 0.5) ** 2) - 0.12)
    x, y, z = points(5, 5, 5)
    write_vol(os.path.join(here, "octahedron.vol"), np.abs(x - 0.5) + np.abs(y - 0.5) + np.abs(z - 0.5) - 0.35)
    x, y, z = points(6, 6, 3)
    write_vol(os.path.join(here, "saddle.vol"), 0.14 - x * y)


if __name__ == "__main__":
    main()
