"""Curves (bsplinecurve, linearcurve) rendered by penumbra and by Mitsuba 3.

A small scene of its own, written to a temporary folder: three B-spline
strands (constant, growing and shrinking radii, one crossing the others) and
a bent linear curve with varying radius, over a diffuse floor, under a
constant environment and a small area light, path traced to depth 4. Both
renderers draw it at --spp with two seeds; the script prints the channel
means, their differences relative to Mitsuba's, the same over the image
window the curves cover, and the seed-to-seed difference of each renderer
(the noise the comparison has to be read against). Mitsuba 3 is used only
here, never by penumbra or its tests (pip, in a separate environment):

    PYTHONPATH=build/python /work/mi-venv/bin/python bench/curves_mitsuba.py [--spp 64]
"""
import argparse
import os
import tempfile

from mitsuba_side import compare_two_seeds

BSPLINES = """\
-1.2 -0.6 0.25 0.06
-0.7 -0.3 0.35 0.06
-0.2 -0.5 0.15 0.06
 0.3 -0.2 0.40 0.06
 0.8 -0.4 0.20 0.06
 1.3 -0.1 0.30 0.06

-1.0  0.4 0.20 0.02
-0.5  0.2 0.40 0.05
 0.0  0.5 0.30 0.08
 0.5  0.3 0.50 0.11
 1.0  0.6 0.25 0.14

-0.3 -0.9 0.30 0.10
-0.1 -0.3 0.60 0.08
 0.1  0.2 0.20 0.05
 0.2  0.8 0.50 0.02
"""

LINEAR = """\
-1.1 0.9 0.2 0.05
-0.4 0.6 0.5 0.09
 0.3 1.0 0.3 0.07
 1.0 0.7 0.4 0.04
"""

SCENE = """<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="4"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="45"/>
    <transform name="to_world"><lookat origin="0.3, -2.6, 2.4" target="0, 0.1, 0.2" up="0, 0, 1"/></transform>
    <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
    <film type="hdrfilm"><integer name="width" value="160"/><integer name="height" value="120"/>
      <rfilter type="box"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="0.4"/></emitter>
  <shape type="rectangle">
    <transform name="to_world"><scale value="0.4"/><rotate x="1" angle="180"/><translate x="0.5" y="-0.5" z="2.5"/></transform>
    <emitter type="area"><rgb name="radiance" value="15"/></emitter>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale value="3"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.55"/></bsdf>
  </shape>
  <shape type="bsplinecurve" id="strands">
    <string name="filename" value="strands.txt"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.3, 0.2"/></bsdf>
  </shape>
  <shape type="linearcurve" id="wire">
    <string name="filename" value="wire.txt"/>
    <bsdf type="roughconductor"><float name="alpha" value="0.2"/></bsdf>
  </shape>
</scene>
"""


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--spp", type=int, default=64, help="samples per pixel (default: %(default)s)")
    args = p.parse_args(argv)
    d = tempfile.mkdtemp(prefix="pn_curves_")
    for name, text in (("strands.txt", BSPLINES), ("wire.txt", LINEAR)):
        with open(os.path.join(d, name), "w") as f:
            f.write(text)
    xml = os.path.join(d, "curves.xml")
    with open(xml, "w") as f:
        f.write(SCENE.format(spp=args.spp))
    # the window the curves cover (rows and columns where the two renders
    # with and without them differ would need a third render: a fixed crop)
    compare_two_seeds(xml, args.spp, (slice(20, 100), slice(20, 140)),
                      "curves scene, 160x120, %d spp, seeds 1 and 2" % args.spp, "curve window")


if __name__ == "__main__":
    main()
