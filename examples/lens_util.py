"""The magic-lens scene: a rough dielectric plate whose front surface is a
height field, a diffuse object (Spot) behind it and a textured backdrop.

The camera looks down -z at the plate. The plate's front surface is a grid
of (n, n) vertices over [-half, half]^2 whose z are the heights; its back is
a flat rectangle ``thickness`` below, facing -z. Spot stands behind the plate
in front of an emitting backdrop with a smooth colour pattern (so that every
pixel of the image says where its ray went), lit by a point light above it.
Everything the scene needs is written into one folder.
"""
import os

import numpy as np

import penumbra as pn

MESH_DIR = os.environ.get("PN_MESH_DIR", "/work/shared/data/meshes")

SCENE_XML = """<scene version='3.0.0'>
  <default name='res' value='96'/><default name='spp' value='16'/>
  <integrator type='prb_projective'><integer name='max_depth' value='{max_depth}'/></integrator>
  <sensor type='perspective'><float name='fov' value='{fov}'/>
    <transform name='to_world'><lookat origin='0,0,{cam_z}' target='0,0,0' up='0,1,0'/></transform>
    <sampler type='independent'><integer name='sample_count' value='$spp'/></sampler>
    <film type='hdrfilm'><integer name='width' value='$res'/><integer name='height' value='$res'/>
      <rfilter type='box'/></film></sensor>
  <bsdf type='roughdielectric' id='glass'>
    <string name='distribution' value='{distribution}'/><float name='alpha' value='{alpha}'/>
    <float name='int_ior' value='{ior}'/><float name='ext_ior' value='1.0'/></bsdf>
  <shape type='obj' id='lens'><string name='filename' value='{plate_obj}'/><ref id='glass'/></shape>
  <shape type='rectangle' id='lens_back'><boolean name='flip_normals' value='true'/>
    <transform name='to_world'><scale value='{half}'/><translate z='{back_z}'/></transform><ref id='glass'/></shape>
  <shape type='obj' id='object'><string name='filename' value='{object_obj}'/>
    <transform name='to_world'><rotate y='1' angle='{object_yaw}'/><scale value='{object_scale}'/>
      <translate x='{ox}' y='{oy}' z='{oz}'/></transform>
    <bsdf type='diffuse'><rgb name='reflectance' value='0.85, 0.55, 0.25'/></bsdf></shape>
  <shape type='rectangle' id='backdrop'>
    <transform name='to_world'><scale value='{backdrop_half}'/><translate z='{backdrop_z}'/></transform>
    <bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf>
    <emitter type='area'><texture type='bitmap' name='radiance'>
      <string name='filename' value='{backdrop_png}'/><boolean name='raw' value='true'/></texture></emitter></shape>
  <emitter type='point'><point name='position' x='{light_x}' y='{light_y}' z='{light_z}'/>
    <rgb name='intensity' value='{light_intensity}'/></emitter>
</scene>"""


class LensSetup:
    """The fixed numbers of the scene (lengths in scene units).

    grid: vertices along each side of the height field; half: half the
    plate's side; thickness: from the flat front (z = 0) to the back.
    """

    def __init__(self, grid=24, half=1.0, thickness=0.15, distribution="beckmann", alpha=0.01, ior=1.5,
                 max_depth=4, fov=30.0, cam_z=3.0, object_scale=0.45, object_yaw=70.0,
                 object_pos=(0.0, 0.1, -0.9), backdrop_z=-1.7, backdrop_half=2.5,
                 light=(0.3, 1.2, -0.6), light_intensity=3.0):
        if grid < 3:
            raise ValueError("grid must be >= 3 vertices per side, got %d" % grid)
        self.grid = int(grid)
        self.half = float(half)
        self.thickness = float(thickness)
        self.distribution = distribution
        self.alpha = float(alpha)
        self.ior = float(ior)
        self.max_depth = int(max_depth)
        self.fov = float(fov)
        self.cam_z = float(cam_z)
        self.object_scale = float(object_scale)
        self.object_yaw = float(object_yaw)
        self.object_pos = tuple(float(v) for v in object_pos)
        self.backdrop_z = float(backdrop_z)
        self.backdrop_half = float(backdrop_half)
        self.light = tuple(float(v) for v in light)
        self.light_intensity = float(light_intensity)

    def grid_xy(self):
        """(grid*grid, 2) x, y of the height field's vertices, row-major in y then x."""
        s = np.linspace(-self.half, self.half, self.grid)
        x, y = np.meshgrid(s, s, indexing="xy")
        return np.stack([x.ravel(), y.ravel()], axis=1)

    def grid_faces(self):
        """(2 (grid-1)^2, 3) triangles of the grid, counter-clockwise seen from +z."""
        n = self.grid
        i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="xy")
        a = (j * n + i).ravel()
        b, c, d = a + 1, a + n + 1, a + n
        return np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]).astype(np.int64)


def target_heights(setup, amplitude=0.08):
    """A smooth height field with a known answer: two Gaussian bumps and a
    dip, zero mean, (grid*grid,) heights. Its slopes reach about 0.3."""
    xy = setup.grid_xy() / setup.half
    x, y = xy[:, 0], xy[:, 1]
    h = (np.exp(-((x - 0.35) ** 2 + (y - 0.2) ** 2) / 0.12)
         + 0.8 * np.exp(-((x + 0.4) ** 2 + (y + 0.3) ** 2) / 0.08)
         - 0.7 * np.exp(-((x + 0.1) ** 2 + (y - 0.5) ** 2) / 0.1))
    h = amplitude * h
    return h - h.mean()


def backdrop_texture(size=256):
    """A smooth colour pattern (size, size, 3) in [0.1, 0.9]: crossed sine
    waves of a few periods, each channel its own, so that a displacement
    in any direction changes the colour."""
    s = np.linspace(0.0, 1.0, size, endpoint=False)
    u, v = np.meshgrid(s, s, indexing="xy")
    r = 0.5 + 0.4 * np.sin(2 * np.pi * 5 * u) * np.cos(2 * np.pi * 2 * v)
    g = 0.5 + 0.4 * np.sin(2 * np.pi * 5 * v + 0.7)
    b = 0.5 + 0.4 * np.cos(2 * np.pi * 4 * (u + v))
    return np.stack([r, g, b], axis=2).astype(np.float32)


def write_plate_obj(path, setup, heights):
    """Writes the height field as an OBJ mesh (vertex z = heights)."""
    xy = setup.grid_xy()
    heights = np.asarray(heights, dtype=np.float64).reshape(-1)
    if heights.shape[0] != xy.shape[0]:
        raise ValueError("heights must have %d values (grid %d x %d), got %d"
                         % (xy.shape[0], setup.grid, setup.grid, heights.shape[0]))
    with open(path, "w") as f:
        for (x, y), z in zip(xy, heights):
            f.write("v %.7f %.7f %.7f\n" % (x, y, z))
        for a, b, c in setup.grid_faces() + 1:
            f.write("f %d %d %d\n" % (a, b, c))


def make_scene(setup, folder, heights=None, object_offset=(0.0, 0.0, 0.0), threads=2, **defaults):
    """Writes the scene's files into ``folder`` and loads it.

    heights: the height field's z (None: flat); object_offset: added to the
    object's position. Keyword arguments override the scene's <default>s
    (res, spp). Returns (scene, xml).
    Raises ValueError for heights of the wrong size, SceneError if the scene
    does not load.
    """
    os.makedirs(folder, exist_ok=True)
    if heights is None:
        heights = np.zeros(setup.grid * setup.grid)
    plate = os.path.join(folder, "lens_plate.obj")
    write_plate_obj(plate, setup, heights)
    tex = os.path.join(folder, "lens_backdrop.png")
    if not os.path.exists(tex):
        pn.write_image(tex, backdrop_texture())
    obj = os.path.join(MESH_DIR, "spot_triangulated.obj")
    if not os.path.exists(obj):
        raise FileNotFoundError(2, "Spot's mesh is missing (set PN_MESH_DIR)", obj)
    ox, oy, oz = (p + float(o) for p, o in zip(setup.object_pos, object_offset))
    xml = SCENE_XML.format(
        max_depth=setup.max_depth, fov=setup.fov, cam_z=setup.cam_z, distribution=setup.distribution,
        alpha=setup.alpha, ior=setup.ior, plate_obj=plate, half=setup.half, back_z=-setup.thickness,
        object_obj=obj, object_yaw=setup.object_yaw, object_scale=setup.object_scale, ox=ox, oy=oy, oz=oz,
        backdrop_half=setup.backdrop_half, backdrop_z=setup.backdrop_z, backdrop_png=tex,
        light_x=setup.light[0], light_y=setup.light[1], light_z=setup.light[2],
        light_intensity=setup.light_intensity)
    return pn.load_string(xml, base_dir=folder, threads=threads, **defaults), xml
