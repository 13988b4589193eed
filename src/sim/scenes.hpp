// The named scenes of the simulator (flat, hall, yard, dock, hall_pit, trail).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/scene.hpp"

namespace hfsd {
namespace sim {

/// Names accepted by makeScene(): flat, hall, yard, dock, hall_pit, trail.
std::vector<std::string> sceneNames();

/// Builds a named scene; `seed` jitters object placement (same seed, same scene).
/// Throws std::invalid_argument listing the names for an unknown one.
///
/// "flat": the infinite floor z = 0 (40) and nothing else.
///
/// "hall": a factory hall x in [-30, 30], y in [-20, 20] m. Floor 40; walls 8 m high
///   around it and a ceiling (bounded plane) at z = 8 m, all 50. Six rack rows along x at
///   |y| = 5.5, 10.5, 15.5 (1.1 m deep, x in [-24.3, 24.3]), each 2.5-6 m high (seeded), built
///   from uprights every 2.7 m, shelf decks every 1.4 m and goods on some shelves, all 50.
///   A central aisle |y| < 4.9 holds 8 pallets 1.2 x 0.8 x 0.15 m (99), 4 people (cylinders
///   r 0.25, h 1.75; 30; one of them at x in [3.5, 8]) and a forklift (body 2.2 x 1.2 x 2.0 m,
///   mast and forks; 10) at x in [-12, -8]. No footprint is closer than 3 m to the origin or
///   1.2 m to the x axis, so the sensor can drive along x.
///
/// "yard": an outdoor asphalt area (floor 40). Ahead (y in [-6, 6]) the road is flat to
///   x = 10, rises 6 % to x = 18, 12 % to x = 34 (2.4 m high) and stays level to x = 60; its
///   side faces are retaining walls (52). Sidewalks 0.15 m high (tops 48, curb sides 52) at
///   y in [-8, -6] and [6, 8] for x in [-20, 10). A 20 % loading ramp (49) y in [10, 14],
///   x in [-15, -8) rising to 1.4 m, a dock platform (49) x in [-8, -3) behind it, and a
///   building wall (50) beyond y = 14. Low walls 1 m high (50) along y = -12 and x = -30.
///   A truck box 8 x 2.5 x 3.5 m (10) centred near (-10, -3.5) and a person (30) near (6, 2.5).
///
/// "dock": a loading dock (49, sides 52) level with base_link's floor (z = 0) over a yard
///   1.2 m below (floor z = -1.2, 40). The dock's front edge runs across x = 4-8 m (seeded),
///   its side edge along y = -3 to -5 m (seeded), for x < the front edge; it reaches back to
///   x = -30 and y = 30. A dock leveller ramp (49) goes down from the front edge at 10 % to
///   the yard (12 m long) for y in [2, 5.5], between side walls (50) 0.2 m thick reaching
///   0.5 m above the dock. A building wall (50) on the dock at x = -12 (for y from the side
///   edge to 20), a person (30) in the yard beyond the side edge. Scene::dropEdges(0.15)
///   lists the true edges.
///
/// "hall_pit": the hall of the same seed with a pit (40, walls 52) 2 m along x, 1 m across
///   (|y| < 0.5) and 0.5 m deep starting 5-8 m ahead, and a stairwell going down (49, risers
///   52), |y| < 0.6: its top edge 4.5-6 m behind the origin, 10 steps of 0.18 m rise and
///   0.28 m tread going away from the origin, then a landing 1.8 m down. Separate from
///   "hall" so the hall's figures stay as they are.
///
/// "trail": off-road. A dirt track (49, +-1.5 cm bumps) |y| < 1.5 through grass (72, +-5 cm
///   bumps) out to |y| = 60, both on one profile along x: level for x in [-14, 12), rising
///   20 deg (dz/dx 0.36) to 2.88 m at x = 20, level beyond to x = 100. Behind the track's
///   end a grass bank rises 24 deg (0.45) from x = -14 to 4.5 m at x = -24, then a level
///   field. A ditch (72, walls 52) 1 m wide, 0.4 m deep right of the track, x in [-8, 10).
///   A puddle on the track near x = 6 (a patch labelled 0: no return). 16 trees on the level
///   ground at |y| in [3, 14] (x in [-12, 11] and [21, 40]): trunks (cylinders r 0.12-0.35 m,
///   6-12 m; 71) with 3-4 roots (boxes 8-15 cm high, 71) and 1-2 low branches 1.2-2.5 m up
///   (71), 1-3 undergrowth shrubs at the foot 0.1-0.45 m above the grass (99), a leaf-litter
///   mat (70) and a canopy (cylinder from 3.5-5 m, 70). 6 bushes (70), a fallen log (box
///   3-4.5 m x 0.45 x 0.45, 71) in the grass near x = 4-9, a person (30) on the track at
///   x in [8.5, 10.5]. Nothing but grass is within 3.5 m of the origin, and the sensor can
///   drive along x over the level stretch.
Scene makeScene(const std::string& name, std::uint32_t seed = 1);

}  // namespace sim
}  // namespace hfsd
