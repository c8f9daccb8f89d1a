"""penumbra and Mitsuba 3 side by side on the compatibility scenes.

Every scene in tests/data/compat/features/ (each written for Mitsuba 3 and
exercising one feature of its scene format: includes and paths, forward
references, top-level emitters, spectra, serialized meshes, cylinders, spot
lights, several sensors, ...) is loaded unchanged by both renderers and each
of its sensors rendered at equal spp with different random numbers. The
script prints, per scene and sensor, both renderers' channel means, their
largest relative difference, and the image RMSE between the renderers over
the RMSE between two penumbra seeds: noise alone gives about 1 (two
independent estimates of one image), a real difference more.

Mitsuba is not a dependency of penumbra: install it apart, for example in a
virtual environment (`python3 -m venv /tmp/mi && /tmp/mi/bin/pip install
mitsuba numpy`), and run from the repository root after `make`:

    PYTHONPATH=build/python /tmp/mi/bin/python bench/mitsuba_compat.py [--spp 256] [--only NAME]

(penumbra's module must be built for the same Python version.)
"""
import argparse
import glob
import os
import sys

import numpy as np

import penumbra as pn

try:
    import mitsuba as mi
except ImportError:
    sys.exit("mitsuba_compat.py: Mitsuba 3 is not installed (pip install mitsuba); see the docstring")

HERE = os.path.dirname(os.path.abspath(__file__))
FEATURES = os.path.join(HERE, "..", "tests", "data", "compat", "features")


def compare(path, spp):
    """Yields (sensor, penumbra means, Mitsuba means, max relative mean
    difference, RMSE ratio) for each sensor of the scene at `path`."""
    scene = pn.load_file(path, spp=str(spp))
    ms = mi.load_file(path, spp=spp)
    for s in range(len(ms.sensors())):
        a = pn.render(scene, seed=1, sensor=s)
        b = pn.render(scene, seed=2, sensor=s)
        m = np.array(mi.render(ms, seed=1, sensor=s))[..., :3]
        am, mm = a.reshape(-1, 3).mean(axis=0), m.reshape(-1, 3).mean(axis=0)
        diff = np.max(np.abs(am - mm) / np.maximum(mm, 1e-12))
        noise = np.sqrt(np.mean((a - b) ** 2))
        ratio = np.sqrt(np.mean((a - m) ** 2)) / max(noise, 1e-12)
        yield s, am, mm, diff, ratio


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--spp", type=int, default=256, help="samples per pixel (default: %(default)s)")
    p.add_argument("--only", help="run the scenes whose file name contains this text")
    args = p.parse_args(argv)
    mi.set_variant("scalar_rgb")
    print("%-24s %-6s %-26s %-26s %-9s %s" % ("scene", "sensor", "penumbra mean RGB", "Mitsuba mean RGB",
                                            "max diff", "RMSE / seed-to-seed RMSE"))
    for path in sorted(glob.glob(os.path.join(FEATURES, "*.xml"))):
        name = os.path.basename(path)
        if args.only and args.only not in name:
            continue
        for s, am, mm, diff, ratio in compare(path, args.spp):
            print("%-24s %-6d %-26s %-26s %7.2f %% %6.2f" % (name, s, np.array2string(am, precision=4),
                                                            np.array2string(mm, precision=4), 100 * diff, ratio))


if __name__ == "__main__":
    main()
