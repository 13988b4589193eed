# Parameters of hfsd/FreeSpaceNodelet (private namespace).
# Generated from the parameter tables (src/core/param_table.cpp, src/ros/nodelet_params.cpp)
# by ./scripts/gen_params.sh: do not edit (docs/parameters.md).
# Loaded by launch/hfsd.launch; every one can be changed live with dynamic_reconfigure
# (cfg/HFSD.cfg) but those marked "read once at load".

# --- detector
method: local                 # {paper local}; local: local height continuity walked outward along each image column; paper: the paper's H-FSD (eq. 7, 8)
sensor: kitti                 # {kitti hdl64 vlp16 os0-32 os0-64 os0-128 os1-32 os1-64 os1-128 os2-32 os2-64 os2-128 pandar64 pandar40p vlp32c hdl32 os1-32-g}; projection preset: kitti/hdl64 (64 x 2048, +2.0/-24.9 deg), vlp16 (16 x 1800, +-15 deg), os0-32/64/128 (+-45 deg), os1-32/64/128 (+-22.5 deg), os2-32/64/128 (+-11.25 deg); Ouster presets have 2048 columns; pandar64, pandar40p, vlp32c, hdl32 and os1-32-g (OS1-32 with gradient beam spacing, 1024 columns) carry their beam tables (each beam its own row)
projection: auto              # {auto organized spherical}; auto: organized clouds (height > 1) are the image, unorganized ones are projected; organized: the cloud is the image; spherical: always projected with the K matrix
rows: 0                       # px; [0, 4096]; image height h of the K matrix; 0: from sensor
cols: 0                       # px; [0, 65536]; image width w of the K matrix; 0: from sensor
fov_up: 0.0                   # deg; [-90, 90]; inclination of the image's top edge; fov_up = fov_down = 0: from sensor
fov_down: 0.0                 # deg; [-90, 90]; inclination of the image's bottom edge
row_source: auto              # {inclination firing_order auto ring}; rows of projected points: inclination (the K matrix, theta = asin(z/r), or the preset's beam table), firing_order (ring index from the point order, KITTI), ring (the cloud's ring field), auto (the ring field when every ring is a row, else firing order when it yields exactly rows rings)
organized_transposed: false   # organized input whose rows are firings and columns lasers (velodyne_pointcloud)
normal_z_min: 0.9             # [0, 1]; paper: lower bound of cos(gamma) for V (eq. 7)
sigma_factor: 1.0             # [1e-06, 100]; paper: k in |z - mu_V| < k sigma_V (eq. 8)
min_range: 0.0                # m; [0, 1000]; returns closer than this are invalid (no return)
max_range: 300.0              # m; [0, 10000]; returns farther than this are invalid (must exceed min_range)
max_points: 4194304           # points; [1, 2147483647]; larger clouds (width x height) are refused with their size before anything is allocated (the detector needs about 30 bytes per point)
ground_height: 0.0            # m; [-100, 100]; local: ground height at the vehicle in target_frame
ground_search: 1.0            # m; [0, 100]; local: estimate the ground height per cloud within +- this of ground_height (0: trust it)
tight_tolerance: 0.05         # m; [0, 100]; local: height tolerance of rule (a), any normal
height_tolerance: 0.1         # m; [0, 100]; local: height tolerance of rule (b)
tolerance_slope: 0.05         # m/m; [0, 100]; local: growth of the (b), (c) tolerances per m of horizontal distance
local_normal_z_min: 0.8       # [0, 1]; local: cos(gamma) bound of rule (b)
step_height: 0.25             # m; [0, 100]; local: largest step onto a flat surface (a curb), rule (c)
step_normal_z_min: 0.95       # [0, 1]; local: cos(gamma) bound of rule (c)
min_step_surface: 1.0         # m; [0, 100]; local: smallest extent of a surface reached by a jump up (else an obstacle: a pallet top)
max_gradient: 0.35            # m/m; [0, 100]; local: rise over run allowed from the last ground pixel
height_noise: 0.03            # m; [0, 100]; local: height change allowed with no horizontal progress
stencil_range_ratio: 1.5      # [0, 100]; local: a normal is trusted only when its stencil's ranges stay within this ratio (0: off, else >= 1)
threads: 1                    # [1, 64]; bands each stage (range image, normals, classification, point labels) is split into and run on OpenCV's thread pool; 1: one thread, no pool. Labels identical for any value (test_threads); the nearest-range scatter of a projection stays on one thread. The core's no-allocation-per-cloud guarantee is for 1: OpenCV's pool may allocate per call
down_slope: 0.15              # m/m; [0, 100]; local: growth of rule (b)'s tolerance below the last ground pixel per m of horizontal distance (downhill roads)
neighbour_band: 0.12          # m; [0, 100]; local: after the walk, an obstacle pixel within this below (and half of it above) its neighbourhood's mean ground height becomes ground when its column continues it, then one at the height of 3 ground pixels around it (not a wall foot); 0: off
reflection_depth: 0.5         # m; [0, 100]; local: points this far below the ground are invalid (reflections), unless level and facing up (a lower level beyond a drop: ground); 0: keep them
terrain_class: true           # local: split the ground into paved (label 1, drivable) and terrain (label 3: rough or unpaved: grass, soil, gravel); false: all ground is label 1
terrain_roughness: 0.008      # m; [1e-06, 1]; local: ground is terrain where its roughness along the rings (mean |z(c-k) - 2z(c) + z(c+k)|/2 over 3 rows x ~3.5 deg) times its intensity relative to the ground under the vehicle, to the power terrain_intensity_power, exceeds this
terrain_intensity_power: 2    # [0, 4]; local: exponent of the relative intensity; 0: roughness alone (also what a cloud without an intensity field gets)
terrain_reference_range: 10.0  # m; [0.01, 1000]; local: the ground within this horizontal distance is the surface the intensity is relative to
terrain_rough_height: 0.12    # m; [0, 1]; local: an obstacle pixel this close to the ground around it, rough and gently sloped (not a wall's foot, not a box's rim), is terrain (label 3); 0: off
terrain_slope: 0.8            # m/m; [0, 10]; local: an obstacle pixel that continues its column's ground on a sloped surface facing up (a grass bank), rising no more than this per m, is terrain (label 3), never paved; 0: off

# --- grid
grid_resolution: 0.1          # m; [1e-06, 1000]; cell size of free_space_grid
grid_size: 40.0               # m; [1e-06, 100000]; side of the square grid, centred on the vehicle (at most 4000 cells a side: 400 m at 0.1 m)
grid_min_height: 0.05         # m; [-100, 100]; obstacle points lower than this above the local ground neither occupy, block nor cluster
grid_max_height: 2.5          # m; [-100, 100]; obstacle points higher than this above the local ground (overhangs, a ceiling) neither occupy, block nor cluster
grid_see_over_obstacles: false  # true: floor seen beyond an obstacle is free, only its shadow stays unknown; false: a column frees nothing beyond its first obstacle
grid_drop_height: 0.15        # m; [0, 100]; where the ground ends in a drop deeper than this (a dock edge, a pit, stairs down) the edge cells are occupied and published on drop_edges; 0: off
grid_terrain: not_free        # {free cost not_free}; what a cell freed by terrain (label 3: grass, soil, gravel) becomes: not_free (occupied, 100: forklifts and cars stay on paved ground), cost (grid_terrain_cost), free (0, as paved ground: off-road robots); occupied wins over terrain, terrain over free; a drop stays a drop
grid_terrain_cost: 50         # [1, 99]; the cell value of terrain with grid_terrain cost (costmap_2d's static layer reads 1-99 as a cost with trinary_costmap false)

# --- clusters
cluster_tolerance: 0.4        # m; [1e-06, 1000]; neighbouring obstacle pixels closer than this + 2 beam spacings are one object
cluster_min_points: 10        # points; [1, 1e+09]; smaller groups (range-image points) are no cluster
cluster_max_points: 100000    # points; [1, 1e+09]; larger groups are no cluster (walls, racks)

# --- wrapper
target_frame: base_link       # vehicle frame, z up (REP-103)
output_frame: target          # {target sensor}; target or sensor: frame of the ground/obstacles x/y/z
organized_output: false       # keep H x W in ground/obstacles, NaN x/y/z for non-members
tf_timeout: 0.1               # s; [0, 3600]; longest a cloud waits in the tf queue for its sensor -> target transform (in ros::Time: simulated seconds under use_sim_time); no thread waits
log_clouds: false             # one info line per processed cloud
grid_frame: ""                # frame of free_space_grid (z up, e.g. odom); empty: target_frame
queue_size: 1                 # [1, 1000]; input queue (1: the newest cloud wins) (read once at load)
tf_queue_size: 10             # clouds; [1, 1000]; clouds waiting for their transforms at most; one more drops the oldest (read once at load)
error_log_period: 5.0         # s; [0, 1e+09]; the same cause of a dropped cloud is logged again after this at the earliest (0: every time) (read once at load)
lazy: true                    # subscribe to points only while an output has a subscriber (read once at load)
