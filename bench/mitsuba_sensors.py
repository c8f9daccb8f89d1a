"""penumbra and Mitsuba 3 side by side through the orthographic and thinlens sensors.

One scene (a diffuse sphere and a glossy one on a floor under an area light,
path tracing to depth 4, 64x48 so that the film's aspect ratio counts) is
seen through each sensor, rendered by penumbra through the Python module and
by Mitsuba 3 (`scalar_rgb`) at equal spp with different random numbers, and
the mean of each channel is compared, with the difference between two
penumbra seeds as the yardstick. A second figure compares the images' left
and right halves and top and bottom halves (their means), which a film
flipped or stretched along one axis would not pass, and a third the image
RMSE between the renderers over that between two penumbra seeds (noise
alone gives about 1).

Mitsuba is not a dependency of penumbra: install it apart (see
bench/mitsuba_materials.py) and run from the repository root after `make`:

    PYTHONPATH=build/python /tmp/mi/bin/python bench/mitsuba_sensors.py [--spp 256]
"""
import argparse
import sys

import numpy as np

import penumbra as pn

try:
    import mitsuba as mi
except ImportError:
    sys.exit("mitsuba_sensors.py: Mitsuba 3 is not installed (pip install mitsuba); see the docstring")

SCENE = """<scene version='3.0.0'>
  <integrator type='path'><integer name='max_depth' value='4'/></integrator>
  SENSOR
  <shape type='rectangle'><emitter type='area'><rgb name='radiance' value='20'/></emitter>
    <transform name='to_world'><scale value='0.5'/><rotate x='1' angle='180'/><translate x='1' y='-1' z='3'/></transform>
  </shape>
  <emitter type='constant'><rgb name='radiance' value='0.1'/></emitter>
  <shape type='sphere'><point name='center' x='-0.4' y='0' z='0.5'/><float name='radius' value='0.5'/>
    <bsdf type='diffuse'><rgb name='reflectance' value='0.7 0.3 0.1'/></bsdf>
  </shape>
  <shape type='sphere'><point name='center' x='0.7' y='0.6' z='0.35'/><float name='radius' value='0.35'/>
    <bsdf type='roughconductor'><string name='distribution' value='ggx'/><float name='alpha' value='0.2'/></bsdf>
  </shape>
  <shape type='rectangle'><transform name='to_world'><scale value='3'/></transform>
    <bsdf type='diffuse'><rgb name='reflectance' value='0.5 0.5 0.5'/></bsdf>
  </shape>
</scene>"""

FILM = """<sampler type='independent'><integer name='sample_count' value='$spp'/></sampler>
    <film type='hdrfilm'><integer name='width' value='64'/><integer name='height' value='48'/>
      <rfilter type='box'/></film>"""

SENSORS = {
    # to_world's scale sets the view's extent: 3.2 x 2.4 world units
    "orthographic": """<sensor type='orthographic'>
    <transform name='to_world'><scale x='1.6' y='1.6'/><lookat origin='0.5,-4,3' target='0.2,0,0.4' up='0,0,1'/></transform>
    FILM</sensor>""",
    "orthographic, near clip": """<sensor type='orthographic'><float name='near_clip' value='4.6'/>
    <transform name='to_world'><scale x='1.6' y='1.6'/><lookat origin='0.5,-4,3' target='0.2,0,0.4' up='0,0,1'/></transform>
    FILM</sensor>""",
    "thinlens": """<sensor type='thinlens'><float name='fov' value='40'/>
    <float name='aperture_radius' value='0.15'/><float name='focus_distance' value='3.2'/>
    <transform name='to_world'><lookat origin='0.5,-4,2' target='0,0,0.4' up='0,0,1'/></transform>
    FILM</sensor>""",
    "thinlens, fov_axis y": """<sensor type='thinlens'><float name='fov' value='30'/><string name='fov_axis' value='y'/>
    <float name='aperture_radius' value='0.3'/><float name='focus_distance' value='5'/>
    <transform name='to_world'><lookat origin='0.5,-4,2' target='0,0,0.4' up='0,0,1'/></transform>
    FILM</sensor>""",
}


def halves(img):
    """Means of the left, right, top and bottom halves (all channels)."""
    h, w = img.shape[:2]
    return np.array([img[:, : w // 2].mean(), img[:, w // 2:].mean(), img[: h // 2].mean(), img[h // 2:].mean()])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--spp", type=int, default=256, help="samples per pixel (default: %(default)s)")
    p.add_argument("--only", help="run the sensors whose name contains this text")
    args = p.parse_args(argv)
    mi.set_variant("scalar_rgb")
    print("%-24s %-26s %-26s %-9s %-9s %-9s %s" % ("sensor", "penumbra mean RGB", "Mitsuba mean RGB", "max diff",
                                                  "halves", "RMSE", "seed-to-seed (penumbra)"))
    for name, sensor in SENSORS.items():
        if args.only and args.only not in name:
            continue
        xml = SCENE.replace("SENSOR", sensor.replace("FILM", FILM))
        scene = pn.load_string(xml, spp=str(args.spp))
        ia = np.asarray(pn.render(scene, seed=1)).reshape(48, 64, 3)
        ib = np.asarray(pn.render(scene, seed=2)).reshape(48, 64, 3)
        a, b = ia.reshape(-1, 3).mean(axis=0), ib.reshape(-1, 3).mean(axis=0)
        ms = mi.load_string(xml, spp=str(args.spp))
        im = np.array(mi.render(ms, seed=1)).reshape(48, 64, 3)
        m = im.reshape(-1, 3).mean(axis=0)
        diff = np.max(np.abs(a - m) / m)
        hdiff = np.max(np.abs(halves(ia) - halves(im)) / halves(im))
        noise = np.max(np.abs(a - b) / b)
        ratio = np.sqrt(np.mean((ia - im) ** 2)) / np.sqrt(np.mean((ia - ib) ** 2))
        print("%-24s %-26s %-26s %7.2f %% %7.2f %% %7.2f   %8.2f %%" % (name, np.array2string(a, precision=4),
                                                                     np.array2string(m, precision=4), 100 * diff,
                                                                     100 * hdiff, ratio, 100 * noise))


if __name__ == "__main__":
    main()
