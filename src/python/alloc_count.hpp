// C++ heap allocations made by this module's code on the calling thread (alloc_count.cpp).
#pragma once

#include <cstddef>

namespace hfsd {
namespace python {

/// Calls of operator new (any form) on this thread so far.
std::size_t allocationCount();

/// False in sanitizer builds, where operator new is the runtime's and nothing is counted.
bool countsAllocations();

}  // namespace python
}  // namespace hfsd
