"""penumbra and Mitsuba 3 side by side on one scene per material.

Each scene (a sphere on a floor under an area light, or a spot light for
the last, path tracing to depth 4, 64x64) is rendered by penumbra through the Python module and by Mitsuba 3
(`scalar_rgb`, the variant that needs no LLVM) at equal spp with different
random numbers, and the mean of each channel is compared. Two independent
estimates of one image differ by noise alone: the script also prints the
difference between two penumbra seeds, the yardstick for the comparison.

Mitsuba is not a dependency of penumbra: install it apart, for example in a
virtual environment (`python3 -m venv /tmp/mi && /tmp/mi/bin/pip install
mitsuba numpy`), and run from the repository root after `make`:

    PYTHONPATH=build/python /tmp/mi/bin/python bench/mitsuba_materials.py [--spp 256]

(penumbra's module must be built for the same Python version.)
"""
import argparse
import os
import sys
import tempfile

import numpy as np

import penumbra as pn

try:
    import mitsuba as mi
except ImportError:
    sys.exit("mitsuba_materials.py: Mitsuba 3 is not installed (pip install mitsuba); see the docstring")

SCENE = """<scene version='3.0.0'>
  <integrator type='path'><integer name='max_depth' value='4'/></integrator>
  <sensor type='perspective'><float name='fov' value='35'/>
    <transform name='to_world'><lookat origin='0,-4,2' target='0,0,0.5' up='0,0,1'/></transform>
    <sampler type='independent'><integer name='sample_count' value='$spp'/></sampler>
    <film type='hdrfilm'><integer name='width' value='64'/><integer name='height' value='64'/>
      <rfilter type='box'/></film>
  </sensor>
LIGHT
  <emitter type='constant'><rgb name='radiance' value='0.1'/></emitter>
  <shape type='sphere'><point name='center' x='0' y='0' z='0.7'/><float name='radius' value='0.7'/>
    MATERIAL
  </shape>
  <shape type='rectangle'><transform name='to_world'><scale value='3'/></transform>
    FLOOR
  </shape>
</scene>"""

AREA_LIGHT = """<shape type='rectangle'><emitter type='area'><rgb name='radiance' value='20'/></emitter>
    <transform name='to_world'><scale value='0.5'/><rotate x='1' angle='180'/><translate x='1' y='-1' z='3'/></transform>
  </shape>"""
SPOT_LIGHT = """<emitter type='spot'><rgb name='intensity' value='40'/><float name='cutoff_angle' value='25'/>
    <transform name='to_world'><lookat origin='1,-1,3' target='0,0,0.3' up='0,0,1'/></transform></emitter>"""

MATERIALS = {
    "roughplastic ggx 0.3": "<bsdf type='roughplastic'><string name='distribution' value='ggx'/>"
                            "<float name='alpha' value='0.3'/>"
                            "<rgb name='diffuse_reflectance' value='0.7 0.3 0.1'/></bsdf>",
    "roughplastic beckmann 0.1": "<bsdf type='roughplastic'><rgb name='diffuse_reflectance' value='0.1 0.4 0.7'/>"
                                 "</bsdf>",
    "roughplastic nonlinear": "<bsdf type='roughplastic'><string name='distribution' value='ggx'/>"
                              "<float name='alpha' value='0.5'/><boolean name='nonlinear' value='true'/>"
                              "<float name='int_ior' value='1.7'/>"
                              "<rgb name='diffuse_reflectance' value='0.9 0.6 0.3'/></bsdf>",
    "plastic": "<bsdf type='plastic'><rgb name='diffuse_reflectance' value='0.7 0.3 0.1'/></bsdf>",
    "roughconductor": "<bsdf type='roughconductor'><string name='material' value='Au'/>"
                      "<string name='distribution' value='ggx'/><float name='alpha' value='0.2'/></bsdf>",
    "roughdielectric": "<bsdf type='roughdielectric'><string name='distribution' value='ggx'/>"
                       "<float name='alpha' value='0.2'/></bsdf>",
    "thindielectric": "<bsdf type='thindielectric'/>",
    "checkerboard": "<bsdf type='diffuse'><texture type='checkerboard' name='reflectance'>"
                    "<rgb name='color0' value='0.8 0.2 0.1'/><rgb name='color1' value='0.1 0.3 0.7'/>"
                    "<transform name='to_uv'><scale x='6' y='3'/></transform></texture></bsdf>",
    "spot light, roughplastic": "<bsdf type='roughplastic'><string name='distribution' value='ggx'/>"
                                "<float name='alpha' value='0.3'/>"
                                "<rgb name='diffuse_reflectance' value='0.7 0.3 0.1'/></bsdf>",
    "roughconductor aniso ggx": "<bsdf type='roughconductor'><string name='material' value='Cu'/>"
                                "<string name='distribution' value='ggx'/><float name='alpha_u' value='0.05'/>"
                                "<float name='alpha_v' value='0.4'/></bsdf>",
    "roughconductor aniso beckmann": "<bsdf type='roughconductor'><string name='material' value='Al'/>"
                                     "<float name='alpha_u' value='0.3'/><float name='alpha_v' value='0.08'/>"
                                     "<boolean name='sample_visible' value='false'/></bsdf>",
    # on the floor (a uv-mapped mesh: the tangent follows dp/du), the sphere diffuse
    "floor: roughconductor aniso": "<bsdf type='roughconductor'><string name='material' value='Ag'/>"
                                   "<string name='distribution' value='ggx'/><float name='alpha_u' value='0.03'/>"
                                   "<float name='alpha_v' value='0.3'/></bsdf>",
    "blendbsdf": "<bsdf type='blendbsdf'><float name='weight' value='0.3'/>"
                 "<bsdf type='diffuse'><rgb name='reflectance' value='0.2 0.6 0.3'/></bsdf>"
                 "<bsdf type='roughconductor'><string name='material' value='Au'/>"
                 "<string name='distribution' value='ggx'/><float name='alpha' value='0.15'/></bsdf></bsdf>",
    # the weight a bitmap (WEIGHT_EXR, written by main): a checkerboard's scalar lookups in Mitsuba swap
    # color0 and color1 (its eval_1 and eval disagree), penumbra's do not
    "blendbsdf bitmap weight, nested": "<bsdf type='blendbsdf'><texture type='bitmap' name='weight'>"
                                       "<string name='filename' value='WEIGHT_EXR'/></texture>"
                                       "<bsdf type='roughplastic'><rgb name='diffuse_reflectance' value='0.7 0.2 0.1'/>"
                                       "</bsdf><bsdf type='blendbsdf'><float name='weight' value='0.5'/>"
                                       "<bsdf type='diffuse'><rgb name='reflectance' value='0.2 0.3 0.6'/></bsdf>"
                                       "<bsdf type='roughconductor'><string name='material' value='Cu'/>"
                                       "<float name='alpha_u' value='0.05'/><float name='alpha_v' value='0.3'/></bsdf>"
                                       "</bsdf></bsdf>",
    # a delta lobe in a blend: Mitsuba weighs the delta sample by the mixture of its discrete probability
    # and the other bsdf's density, which biases its estimate (see docs/benchmarks.md)
    "blendbsdf with delta lobes": "<bsdf type='blendbsdf'><float name='weight' value='0.5'/>"
                                  "<bsdf type='plastic'/><bsdf type='conductor'/></bsdf>",
    "mask 0.4 roughplastic": "<bsdf type='mask'><float name='opacity' value='0.4'/>"
                             "<bsdf type='roughplastic'><rgb name='diffuse_reflectance' value='0.7 0.3 0.1'/></bsdf>"
                             "</bsdf>",
    "mask bitmap opacity": "<bsdf type='mask'><texture type='bitmap' name='opacity'>"
                           "<string name='filename' value='WEIGHT_EXR'/></texture>"
                           "<bsdf type='diffuse'><rgb name='reflectance' value='0.2 0.6 0.3'/></bsdf></bsdf>",
    # the sphere's inside seen through its front: the nested diffuse from below (Mitsuba refuses
    # twosided around a mask, which transmits; a twosided nested in the mask is its way)
    "mask 0.5 of twosided": "<bsdf type='mask'><float name='opacity' value='0.5'/><bsdf type='twosided'>"
                            "<bsdf type='diffuse'><rgb name='reflectance' value='0.8 0.4 0.2'/></bsdf></bsdf></bsdf>",
}

DIFFUSE = "<bsdf type='diffuse'><rgb name='reflectance' value='0.5 0.5 0.5'/></bsdf>"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--spp", type=int, default=256, help="samples per pixel (default: %(default)s)")
    p.add_argument("--only", help="run the materials whose name contains this text")
    args = p.parse_args(argv)
    mi.set_variant("scalar_rgb")
    tmp = tempfile.mkdtemp(prefix="pn_mi_materials_")
    weight_exr = os.path.join(tmp, "weight.exr")
    u, v = np.meshgrid(np.linspace(0, 1, 64), np.linspace(0, 1, 32))
    mi.Bitmap((0.5 + 0.4 * np.sin(6.283185 * 3 * u) * np.cos(6.283185 * v)).astype(np.float32)[..., None]).write(
        weight_exr)
    print("%-28s %-26s %-26s %-10s %s" % ("material", "penumbra mean RGB", "Mitsuba mean RGB", "max diff",
                                          "seed-to-seed (penumbra)"))
    for name, mat in MATERIALS.items():
        if args.only and args.only not in name:
            continue
        light = SPOT_LIGHT if name.startswith("spot light") else AREA_LIGHT
        floor = name.startswith("floor:")
        xml = SCENE.replace("MATERIAL", DIFFUSE if floor else mat).replace("FLOOR", mat if floor else DIFFUSE)
        xml = xml.replace("LIGHT", light).replace("WEIGHT_EXR", weight_exr)
        scene = pn.load_string(xml, spp=str(args.spp))
        a = pn.render(scene, seed=1).reshape(-1, 3).mean(axis=0)
        b = pn.render(scene, seed=2).reshape(-1, 3).mean(axis=0)
        ms = mi.load_string(xml, spp=str(args.spp))
        m = np.array(mi.render(ms, seed=1)).reshape(-1, 3).mean(axis=0)
        diff = np.max(np.abs(a - m) / m)
        noise = np.max(np.abs(a - b) / b)
        print("%-28s %-26s %-26s %8.2f %% %8.2f %%" % (name, np.array2string(a, precision=4),
                                                       np.array2string(m, precision=4), 100 * diff, 100 * noise))


if __name__ == "__main__":
    main()
