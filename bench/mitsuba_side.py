"""What the side-by-side scripts of bench/ share: one scene rendered by
penumbra and by Mitsuba 3 (scalar_rgb) at two seeds each, and the comparison
they print (channel means of the whole image and of a window, their
difference against the seed-to-seed difference, and the relative RMSE of
8x8-block means between the renderers against the same between Mitsuba's
seeds). Imported by curves_mitsuba.py and sdf_mitsuba.py; not a script."""
import numpy as np

import penumbra as pn


def blocks(im, b=8):
    """Means over b x b-pixel blocks of an (H, W, 3) image."""
    h, w = im.shape[0] // b * b, im.shape[1] // b * b
    return im[:h, :w].reshape(h // b, b, w // b, b, 3).mean(axis=(1, 3))


def compare_two_seeds(xml, spp, window, title, window_label):
    """Renders the scene file xml with both renderers at seeds 1 and 2,
    prints the comparison under `title` (`window`: a (rows, columns) pair of
    slices named window_label) and returns {"penumbra": [img1, img2],
    "Mitsuba": [img1, img2]} as float64 arrays."""
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    imgs = {"penumbra": [], "Mitsuba": []}
    for seed in (1, 2):
        imgs["penumbra"].append(np.asarray(pn.render(pn.load_file(xml), seed=seed), np.float64))
        imgs["Mitsuba"].append(np.array(mi.render(mi.load_file(xml), seed=seed, spp=spp), np.float64))
    print(title)
    for label, sl in (("whole image", (slice(None), slice(None))), (window_label, window)):
        means = {k: np.mean([im[sl].reshape(-1, 3).mean(axis=0) for im in v], axis=0) for k, v in imgs.items()}
        noise = {k: np.abs(v[0][sl].reshape(-1, 3).mean(axis=0) - v[1][sl].reshape(-1, 3).mean(axis=0))
                 / np.maximum(means[k], 1e-6) for k, v in imgs.items()}
        diff = (means["penumbra"] - means["Mitsuba"]) / np.maximum(means["Mitsuba"], 1e-6)
        print("  %-12s penumbra %s  Mitsuba %s  diff %s %%  seed-to-seed %.2f %% / %.2f %%" % (
            label, np.array2string(means["penumbra"], precision=4), np.array2string(means["Mitsuba"], precision=4),
            np.array2string(100 * diff, precision=2), 100 * noise["penumbra"].max(), 100 * noise["Mitsuba"].max()))
    a = blocks(0.5 * (imgs["penumbra"][0] + imgs["penumbra"][1]))
    b = blocks(0.5 * (imgs["Mitsuba"][0] + imgs["Mitsuba"][1]))
    s = blocks(imgs["Mitsuba"][0]) - blocks(imgs["Mitsuba"][1])
    print("  8x8 blocks: relative RMSE penumbra vs Mitsuba %.4f, Mitsuba seed 1 vs 2 %.4f" % (
        np.sqrt(np.sum((a - b) ** 2) / np.sum(b ** 2)), np.sqrt(np.sum(s ** 2) / np.sum(b ** 2))))
    return imgs
