#!/usr/bin/env python3
"""Bird's-eye plot of one LiDAR scan segmented by hfsd (numpy + matplotlib).

    python3 examples/python/birds_eye.py SCAN.bin|SCAN.pcd [--sensor-height 1.73] [--sensor kitti]
                                         [--out birds_eye.png] [--range 30]

Left: the points coloured by label (paved ground grey, terrain green, obstacles red), seen from
above. Right: the free-space grid (free white, occupied black, unknown grey). Saves a PNG and
needs no display (matplotlib's Agg backend).
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hfsd  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scan", help="KITTI .bin or .pcd, sensor frame")
    p.add_argument("--sensor-height", type=float, default=1.73, help="level sensor this high above the ground, m")
    p.add_argument("--sensor", default="kitti", help="sensor preset (hfsd.parameters(): 'sensor' choices)")
    p.add_argument("--out", default="birds_eye.png", help="PNG to write")
    p.add_argument("--range", type=float, default=30.0, help="half the side of the plotted square, m")
    args = p.parse_args()

    points = hfsd.read_points(args.scan)  # (N, 3|4) or organized (H, W, 3|4), float32
    base = hfsd.sensor_height_transform(args.sensor_height)
    result = hfsd.Detector(sensor=args.sensor).detect(points, sensor_to_base=base)

    xyz = points.reshape(-1, points.shape[-1])[:, :3]
    labels = result.labels.reshape(-1)
    colours = {hfsd.GROUND: "0.6", hfsd.TERRAIN: "tab:green", hfsd.OBSTACLE: "tab:red"}

    fig, (ax_points, ax_grid) = plt.subplots(1, 2, figsize=(12, 6))
    for label, colour in colours.items():
        sel = labels == label
        ax_points.scatter(xyz[sel, 0], xyz[sel, 1], s=0.2, c=colour, label=f"{int(sel.sum())} labelled {label}")
    ax_points.set_title(f"{result.n_ground} ground ({result.n_terrain} terrain), {result.n_obstacle} obstacle points")
    ax_points.legend(loc="upper right", markerscale=20, fontsize="small")

    grid = result.grid
    # -1 unknown -> grey, 0 free -> white, 100 occupied -> black (terrain costs in between)
    shade = np.where(grid.data < 0, 0.5, 1.0 - grid.data.astype(np.float32) / 100.0)
    ax_grid.imshow(shade, origin="lower", extent=grid.extent, cmap="gray", vmin=0.0, vmax=1.0)
    ax_grid.set_title(f"free-space grid, {grid.width} x {grid.height} cells of {grid.resolution} m")

    for ax in (ax_points, ax_grid):
        ax.set_xlim(-args.range, args.range)
        ax.set_ylim(-args.range, args.range)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m, forward)")
        ax.set_ylabel("y (m, left)")
        ax.plot(0, 0, marker="^", color="tab:blue")
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)
    print(f"{args.out}: {result}")


if __name__ == "__main__":
    main()
