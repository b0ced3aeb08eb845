#!/usr/bin/env python3
"""The Python side of terrain's side-by-side benchmark: loads the maps the Rust bench wrote, then times one case per
line read from stdin (its name) and answers each with one JSON line, {"name": seconds} or {"name": null} where the
library is missing, so the bench can take turns with it. Run through `cargo bench -p terrain --bench vs_python`."""
import json
import sys
import time

import numpy as np


def cases(big, small):
    out = {}
    try:
        import scipy.ndimage as ndi

        fp3 = np.ones((3, 3), bool)
        y, x = np.mgrid[-10:11, -10:11]
        disc10 = (x * x + y * y) <= 100
        out["erosion_3x3_4096"] = lambda: ndi.grey_erosion(big, footprint=fp3, mode="nearest")
        out["white_tophat_3x3_4096"] = lambda: ndi.white_tophat(big, footprint=fp3, mode="nearest")
        out["erosion_disc10_4096"] = lambda: ndi.grey_erosion(big, footprint=disc10, mode="nearest")
        out["erosion_3x3_1024"] = lambda: ndi.grey_erosion(small, footprint=fp3, mode="nearest")
    except ImportError:
        pass
    try:
        from skimage.segmentation import watershed

        out["flood_watershed_1024"] = lambda: watershed(small, connectivity=2)
        out["flood_watershed_4096"] = lambda: watershed(big, connectivity=2)
    except ImportError:
        pass
    try:
        import richdem as rd

        def dem(a):
            r = rd.rdarray(a.astype(np.float32), no_data=-9999.0)
            r.geotransform = [0.0, 1.0, 0.0, 0.0, 0.0, -1.0]  # else richdem warns on standard output every call
            return r

        r, rb = dem(small), dem(big)
        out["fill_1024"] = lambda: rd.FillDepressions(r, epsilon=False, in_place=False, topology="D8")
        out["fill_4096"] = lambda: rd.FillDepressions(rb, epsilon=False, in_place=False, topology="D8")
    except ImportError:
        pass
    try:
        import fastscapelib as fs

        # Steepest-descent receivers (D8, by slope) and basins; the grid and graph are built once, outside the timing.
        ny, nx = big.shape
        grid = fs.RasterGrid([ny, nx], [1.0, 1.0], fs.NodeStatus.FIXED_VALUE)
        graph = fs.FlowGraph(grid, [fs.SingleFlowRouter()])
        elevation = big.astype(np.float64)

        def basins(grid=grid):  # the graph does not keep its grid alive
            graph.update_routes(elevation)
            return graph.basins()

        out["basins_4096"] = basins
    except ImportError:
        pass
    return out


def main():
    big, small = np.load(sys.argv[1]), np.load(sys.argv[2])
    known = cases(big, small)
    print(json.dumps({"ready": sorted(known)}), flush=True)
    for line in sys.stdin:
        name = line.strip()
        f = known.get(name)
        t = None
        if f is not None:
            s = time.perf_counter()
            f()
            t = time.perf_counter() - s
        print(json.dumps({name: t}), flush=True)


if __name__ == "__main__":
    main()
