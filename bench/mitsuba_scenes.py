"""Which Mitsuba 3 scenes penumbra loads unchanged, and how their renders compare.

Loads every .xml file given (or every .xml in the folders given, not their
include/ folders) with penumbra, and tallies the first error of those that
fail by its cause. With --render, each scene that loads is rendered at --spp by
penumbra and, where Mitsuba 3 is installed (pip, in a separate environment;
never a dependency of penumbra), by Mitsuba's scalar_rgb variant, and the
channel means are compared. For example, against Mitsuba's own documentation
scenes (github.com/mitsuba-renderer/mitsuba-data, docs/scenes):

    PYTHONPATH=build/python /tmp/mi/bin/python bench/mitsuba_scenes.py DATA/docs/scenes \\
        [--render --spp 16 --only cbox]
"""
import argparse
import collections
import glob
import os
import re
import sys

import numpy as np

import penumbra as pn


def scene_files(paths):
    out = []
    for p in paths:
        out += sorted(glob.glob(os.path.join(p, "*.xml"))) if os.path.isdir(p) else [p]
    return out


def cause(message):
    """The error without its file:line prefix and long values, to group by."""
    m = re.sub(r"^[^ ]*:\d+:\d+: ", "", message)
    m = re.sub(r'value="[^"]{20,}"', 'value="..."', m)
    return m.split(" (supported")[0][:110]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("paths", nargs="+", help="scene files or folders of them")
    p.add_argument("--render", action="store_true", help="render the scenes that load, with Mitsuba if installed")
    p.add_argument("--spp", type=int, default=16, help="samples per pixel for --render (default: %(default)s)")
    p.add_argument("--only", help="render only the scenes whose name contains this text")
    args = p.parse_args(argv)
    files = scene_files(args.paths)
    loaded, failures = [], collections.Counter()
    for f in files:
        try:
            import warnings
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                pn.load_file(f)
            loaded.append(f)
        except Exception as e:  # every load error is a finding to tally
            failures[cause(str(e))] += 1
    print("%d of %d scenes load" % (len(loaded), len(files)))
    for c, n in failures.most_common():
        print("  %3d  %s" % (n, c))
    if not args.render:
        return
    try:
        import mitsuba as mi
        mi.set_variant("scalar_rgb")
    except ImportError:
        mi = None
        print("(Mitsuba 3 is not installed: penumbra's means only)")
    for f in loaded:
        if args.only and args.only not in os.path.basename(f):
            continue
        a = pn.render(pn.load_file(f, spp=args.spp), seed=1).reshape(-1, 3).mean(axis=0)
        line = "%-40s penumbra %s" % (os.path.basename(f), np.array2string(a, precision=4))
        if mi is not None:
            m = np.array(mi.render(mi.load_file(f, spp=args.spp), seed=1, spp=args.spp)).reshape(-1, 3).mean(axis=0)
            line += "  Mitsuba %s  max diff %.2f %%" % (np.array2string(m, precision=4),
                                                        100 * np.max(np.abs(a - m) / np.maximum(m, 1e-6)))
        print(line)
        sys.stdout.flush()


if __name__ == "__main__":
    main()
