// Counts the C++ heap allocations of this extension module: the global operator new is
// replaced here with a counting one that forwards to malloc. The module exports nothing but its
// init function (exports.map), so the replacement binds only the code linked into the module
// (the binding, hfsd_core, hfsd_io), never other extension modules or the interpreter.
// Detector.detect() reads the counter around the work it does without the GIL, which lets the
// tests check that a reused detector allocates nothing per cloud.
// Not in sanitizer builds (HFSD_PYTHON_NO_ALLOC_COUNT): there the runtime's operator new serves
// libstdc++, and memory it allocates must not reach a free() of ours (alloc-dealloc mismatch).
#include "python/alloc_count.hpp"

#include <cstdlib>
#include <new>

namespace hfsd {
namespace python {
namespace {
thread_local std::size_t g_allocations = 0;
}  // namespace

std::size_t allocationCount() { return g_allocations; }

#ifdef HFSD_PYTHON_NO_ALLOC_COUNT
bool countsAllocations() { return false; }
#else
bool countsAllocations() { return true; }
#endif

}  // namespace python
}  // namespace hfsd

#ifndef HFSD_PYTHON_NO_ALLOC_COUNT
namespace {
void* countedAlloc(std::size_t size) {
  ++hfsd::python::g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t size) { return countedAlloc(size); }
void* operator new[](std::size_t size) { return countedAlloc(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  ++hfsd::python::g_allocations;
  return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  ++hfsd::python::g_allocations;
  return std::malloc(size == 0 ? 1 : size);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#endif
