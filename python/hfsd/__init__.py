"""hfsd: free-space (ground) and obstacle detection in LiDAR point clouds (H-FSD).

    import numpy as np, hfsd
    points = hfsd.read_kitti_bin("000000.bin")            # (N, 4) float32: x, y, z, remission
    base = np.eye(4); base[2, 3] = 1.73                    # sensor 1.73 m above the ground
    result = hfsd.Detector(sensor="kitti").detect(points, sensor_to_base=base)
    result.labels    # uint8 per point: 0 invalid, 1 ground (paved), 2 obstacle, 3 ground (terrain)
    result.ground, result.obstacle, result.drivable, result.height, result.grid

The detector is the package's C++ core (no ROS needed); its parameters are those of the ROS
nodelet (hfsd.parameters()). In a catkin devel space this package also holds the generated
dynamic_reconfigure module hfsd.cfg.
"""

from ._hfsd import (  # noqa: F401  (the compiled extension, built by the package's CMake)
    GROUND,
    INVALID,
    OBSTACLE,
    TERRAIN,
    Detector,
    Grid,
    Result,
    parameters,
    read_kitti_bin,
    read_pcd,
)


def read_points(path):
    """A KITTI .bin scan (by its extension) or a PCD file as a float32 array, see read_pcd."""
    if str(path).endswith(".bin"):
        return read_kitti_bin(str(path))
    return read_pcd(str(path))


def sensor_height_transform(height):
    """The 4x4 sensor_to_base of a level sensor mounted `height` m above the ground."""
    import numpy as np

    t = np.eye(4)
    t[2, 3] = height
    return t
