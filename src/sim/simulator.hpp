// Labelled synthetic LiDAR, all of it: scenes, the ray caster and packing (for the tools and
// tests that use every part; a source that needs one part includes that part's header).
#pragma once

#include "sim/defaults.hpp"
#include "sim/pack.hpp"
#include "sim/scene.hpp"
#include "sim/scenes.hpp"
#include "sim/simulate.hpp"
