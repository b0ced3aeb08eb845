#!/usr/bin/env python3
"""The Python side of terrain's side-by-side benchmark: times scipy.ndimage, scikit-image and richdem on the maps the
Rust bench wrote, and prints one JSON object. Run through `cargo bench -p terrain --bench vs_python`."""
import json
import sys
import time

import numpy as np


def best(f, runs):
    t = []
    for _ in range(runs):
        s = time.perf_counter()
        f()
        t.append(time.perf_counter() - s)
    return min(t)


def main():
    big, small = np.load(sys.argv[1]), np.load(sys.argv[2])
    out = {}
    import scipy.ndimage as ndi

    fp3 = np.ones((3, 3), bool)
    y, x = np.mgrid[-10:11, -10:11]
    disc10 = (x * x + y * y) <= 100
    out["erosion_3x3_4096"] = best(lambda: ndi.grey_erosion(big, footprint=fp3, mode="nearest"), 3)
    out["erosion_disc10_4096"] = best(lambda: ndi.grey_erosion(big, footprint=disc10, mode="nearest"), 1)
    out["erosion_3x3_1024"] = best(lambda: ndi.grey_erosion(small, footprint=fp3, mode="nearest"), 5)
    try:
        from skimage.segmentation import watershed

        out["flood_watershed_1024"] = best(lambda: watershed(small, connectivity=2), 2)
    except ImportError:
        pass
    try:
        import richdem as rd

        r = rd.rdarray(small.astype(np.float32), no_data=-9999.0)
        out["fill_1024"] = best(lambda: rd.FillDepressions(r, epsilon=False, in_place=False, topology="D8"), 3)
    except ImportError:
        pass
    print(json.dumps(out))


if __name__ == "__main__":
    main()
