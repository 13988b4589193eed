# Parameters of hfsd/FreeSpaceNodelet (private namespace). Loaded by launch/hfsd.launch;
# every tunable below can also be changed live with dynamic_reconfigure (cfg/HFSD.cfg),
# except queue_size, tf_queue_size, error_log_period and lazy, which are read once when the
# nodelet loads.

method: local               # detector: local (column-wise height continuity, default) | paper (H-FSD as published)
sensor: kitti               # preset for spherical projection: kitti hdl64 vlp16 os0-32 os0-64 os0-128
                            #   os1-32 os1-64 os1-128 os2-32 os2-64 os2-128
projection: auto            # auto (organized clouds as they are, others projected) | organized | spherical
rows: 0                     # image rows h; 0 = from the preset
cols: 0                     # image columns w; 0 = from the preset
fov_up: 0.0                 # deg, top edge of row 0; fov_up = fov_down = 0 -> from the preset
fov_down: 0.0               # deg, bottom edge of the last row
row_source: auto            # rows of projected points: auto (firing order when it gives `rows` rings) | inclination (K matrix) | firing_order
organized_transposed: false # organized input has firings as rows, lasers as columns
normal_z_min: 0.90          # cos(gamma) lower bound of the vertical set V (paper eq. 7)
sigma_factor: 1.0           # k of |z - mu_V| < k sigma_V (paper eq. 8)
min_range: 0.0              # m, closer returns are invalid
max_range: 300.0            # m, farther returns are invalid
max_points: 4194304         # larger clouds (width x height points) are refused before anything is allocated
# method local only (rules in include/hfsd/params.hpp)
ground_height: 0.0          # m, ground height at the vehicle in target_frame
ground_search: 1.0          # m, estimate the ground height per cloud within +- this (0 = trust ground_height)
tight_tolerance: 0.05       # m
height_tolerance: 0.10      # m
tolerance_slope: 0.05       # m of tolerance per m of horizontal distance
local_normal_z_min: 0.80    # relaxed cos(gamma) bound
step_height: 0.25           # m, largest step onto a flat surface (curb)
step_normal_z_min: 0.95     # cos(gamma) bound behind a step
min_step_surface: 1.0       # m, smallest extent of a surface reached by a jump up (else: obstacle, e.g. a pallet)
max_gradient: 0.35          # rise over run allowed from the last ground pixel (stops wall climbing)
height_noise: 0.03          # m, height noise allowed with no horizontal progress
stencil_range_ratio: 1.5    # normals trusted when the stencil ranges stay within this ratio; 0 = off
threads: 1                  # >1: split each stage into bands on OpenCV's thread pool (same labels)
reflection_depth: 0.50      # m below the expected ground -> invalid (wet-floor reflections) unless a level lower surface; 0 = keep
down_slope: 0.15            # m of tolerance below the last ground per m of horizontal distance (downhill)
neighbour_band: 0.12        # m; obstacle pixels this close to the neighbourhood's ground become ground; 0 = off
terrain_class: true         # split the ground: paved (label 1, drivable) and terrain (label 3: grass, soil, gravel)
terrain_roughness: 0.008    # m; terrain where roughness along the rings x relative intensity^power exceeds this
terrain_intensity_power: 2  # exponent of the ground's intensity relative to the ground under the vehicle; 0 = roughness alone
terrain_reference_range: 10.0  # m; the ground within this horizontal distance is the intensity reference
target_frame: base_link     # vehicle frame, z up; the height features are computed in it
output_frame: target        # target: ground/obstacles x/y/z in target_frame | sensor: as received
organized_output: false     # true: ground/obstacles keep H x W with NaN x/y/z for non-members
tf_timeout: 0.1             # s, longest a cloud waits in the tf queue for the sensor -> target_frame transform
log_clouds: false           # one info line per processed cloud
# free_space_grid (nav_msgs/OccupancyGrid: 0 free, 100 occupied, -1 unknown) and obstacle_clusters
grid_resolution: 0.10       # m per cell
grid_size: 40.0             # m, side of the square grid, centred on the vehicle (target_frame origin)
grid_min_height: 0.05       # m above the local ground; lower obstacle points neither occupy, block nor cluster
grid_max_height: 2.5        # m above the local ground; higher ones (a beam over the mast, a ceiling) neither
grid_see_over_obstacles: false  # true: floor seen beyond an obstacle is free, only its shadow unknown
                            #   (false: a column frees nothing beyond its first obstacle)
grid_drop_height: 0.15      # m; a drop deeper than this where the ground ends (dock edge, pit, stairs
                            #   down) occupies the edge cells and is published on drop_edges; 0 = off
grid_terrain: not_free      # cells freed by terrain (label 3: grass, soil): not_free (100) | cost | free (0, off-road)
grid_terrain_cost: 50       # cell value of terrain with grid_terrain cost (1-99; costmap_2d: trinary_costmap false)
grid_frame: ""              # grid frame, z up (e.g. odom; looked up in tf); empty = target_frame
cluster_tolerance: 0.40     # m; neighbouring obstacle pixels closer than this + 2 beam spacings are one object
cluster_min_points: 10      # range-image points; smaller groups are no cluster
cluster_max_points: 100000  # larger groups are no cluster (walls, racks)
queue_size: 1               # input queue (1: the newest cloud wins)
tf_queue_size: 10           # clouds waiting for their transforms at most; one more drops the oldest
error_log_period: 5.0       # s; the same cause of a dropped cloud is logged again after this at the earliest (0: every time)
lazy: true                  # subscribe to points only while someone subscribes to an output
