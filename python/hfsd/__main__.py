"""python3 -m hfsd FILE... : segments KITTI .bin scans and PCD files.

Per file, the same summary as hfsd_segment_pcd: a line describing the input and the run, then
the machine-readable line "points=N ground=N obstacles=N invalid=N".
"""

import argparse
import sys

import hfsd


def _parse(argv):
    p = argparse.ArgumentParser(
        prog="python3 -m hfsd",
        description="Ground / obstacle segmentation of KITTI .bin scans and PCD files (organized PCDs stay organized).",
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="KITTI .bin (x, y, z, remission float32) or .pcd")
    p.add_argument("--sensor-height", type=float, default=1.73, metavar="M",
                   help="a level sensor M m above the ground (default 1.73, KITTI's HDL-64E)")
    p.add_argument("--sensor", default="kitti", help="sensor preset (default kitti)")
    p.add_argument("--method", default=None, help="local | paper (default: the detector's, local)")
    p.add_argument("--projection", default=None, help="auto | organized | spherical (default auto)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="any parameter of hfsd.parameters(), repeatable")
    return p.parse_args(argv)


def _typed(name, text):
    for spec in hfsd.parameters():
        if spec["name"] == name:
            kind = spec["type"]
            if kind == "float":
                return float(text)
            if kind == "int":
                return int(text)
            if kind == "bool":
                if text not in ("true", "false", "1", "0"):
                    raise ValueError(f"{name}: '{text}' is not true or false")
                return text in ("true", "1")
            return text
    return text  # unknown: Detector names it


def main(argv=None):
    args = _parse(sys.argv[1:] if argv is None else argv)
    params = {"sensor": args.sensor}
    if args.method is not None:
        params["method"] = args.method
    if args.projection is not None:
        params["projection"] = args.projection
    try:
        for assignment in args.param:
            name, sep, value = assignment.partition("=")
            if not sep or not name:
                raise ValueError(f"'{assignment}': expected name=value")
            params[name] = _typed(name, value)
        detector = hfsd.Detector(**params)
    except (TypeError, ValueError) as e:
        print(f"hfsd: {e}", file=sys.stderr)
        return 2
    base = hfsd.sensor_height_transform(args.sensor_height)
    method = detector.params["method"]
    for path in args.files:
        try:
            points = hfsd.read_points(path)
            result = detector.detect(points, sensor_to_base=base, grid=False)
        except (OSError, ValueError) as e:
            print(f"hfsd: {e}", file=sys.stderr)
            return 1
        if points.ndim == 3:
            width, height = points.shape[1], points.shape[0]
        else:
            width, height = points.shape[0], 1
        kind = "x y z intensity" if points.shape[-1] == 4 else "x y z"
        print(f"{path}: {result.n_points} points ({width} x {height}, {kind}), method {method}, "
              f"sensor {args.sensor}, sensor height {args.sensor_height:g} m")
        print(f"points={result.n_points} ground={result.n_ground} obstacles={result.n_obstacle} "
              f"invalid={result.n_invalid}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
