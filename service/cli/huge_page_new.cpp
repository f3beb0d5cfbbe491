// SPDX-License-Identifier: MIT
// Large allocations on transparent huge pages, for the executables only (the libraries never
// replace operator new: a consumer's process is the consumer's).
//
// Why: M_sub's arrays are tens to hundreds of MiB, written once and then read in neighbourhood
// order. With 4 KiB pages the process spends ~20% of its time in page faults (the kernel zeroes
// and maps every page of every fresh allocation) and the neighbourhood searches miss the TLB.
// Debian's kernels ship THP in "madvise" mode: a region gets 2 MiB pages only when asked. The
// figures (FANDISK N = 20,000: ~30% less wall time, same peak RSS, same output bytes) are in
// docs/performance.md, "Huge pages".
//
// How: the replaceable `operator new(std::size_t)` (which `new[]` and the nothrow forms call)
// takes the block from malloc as the default one does, then advises MADV_HUGEPAGE on the whole
// 2 MiB-aligned pages inside blocks of at least kMinimumBytes. The default operator delete frees
// with free(), so it needs no replacement. madvise is advice: without THP it fails and nothing
// changes. BLUENOISE_HUGE_PAGES=0 in the environment turns it off (for A/B measurements).
// Compiled out under the sanitizers, which replace operator new themselves.
// Tried and not kept: aligning the blocks themselves to 2 MiB (posix_memalign, size rounded up)
// was ~10% faster still, but peak RSS rose from 450 to 600 MiB: every partly used block then
// maps whole huge pages.
#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define BLUENOISE_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define BLUENOISE_SANITIZED 1
#endif
#endif

#ifndef BLUENOISE_SANITIZED
namespace {

constexpr std::uintptr_t kHugePage = std::uintptr_t{2} << 20;
/// The smallest block that can hold a whole huge page (measured: 1, 2 and 4 MiB give the same
/// times; smaller blocks mostly come from memory the malloc arenas reuse anyway).
constexpr std::size_t kMinimumBytes = 2u << 20;

bool huge_pages_enabled() {
  static const bool enabled = [] {
    const char* value = std::getenv("BLUENOISE_HUGE_PAGES");
    return value == nullptr || std::strcmp(value, "0") != 0;
  }();
  return enabled;
}

/// MADV_HUGEPAGE on the whole huge pages inside the block, before any of it is touched.
void advise_huge_pages(void* block, std::size_t bytes) {
  const auto first = reinterpret_cast<std::uintptr_t>(block);
  const std::uintptr_t begin = (first + kHugePage - 1) & ~(kHugePage - 1);
  const std::uintptr_t end = (first + bytes) & ~(kHugePage - 1);
  // The result is ignored on purpose: advice that cannot be taken changes nothing.
  if (end > begin)
    static_cast<void>(madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE));
}

}  // namespace

void* operator new(std::size_t bytes) {
  for (;;) {
    if (void* block = std::malloc(bytes == 0 ? 1 : bytes)) {
      if (bytes >= kMinimumBytes && huge_pages_enabled()) advise_huge_pages(block, bytes);
      return block;
    }
    const std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

void* operator new[](std::size_t bytes) { return ::operator new(bytes); }
#endif
