// Counts the C++ heap allocations of this extension module: the global operator new is
// replaced here with a counting one that forwards to malloc. The module is built with hidden
// visibility (pybind11_add_module), so the replacement binds only the code linked into the
// module (the binding, hfsd_core, hfsd_io), never other extension modules or the interpreter.
// Detector.detect() reads the counter around the work it does without the GIL, which lets the
// tests check that a reused detector allocates nothing per cloud.
#include "python/alloc_count.hpp"

#include <cstdlib>
#include <new>

namespace hfsd {
namespace python {
namespace {
thread_local std::size_t g_allocations = 0;
}  // namespace

std::size_t allocationCount() { return g_allocations; }

}  // namespace python
}  // namespace hfsd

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
