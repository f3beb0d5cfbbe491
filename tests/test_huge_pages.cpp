// SPDX-License-Identifier: MIT
// The executables' operator new (service/cli/huge_page_new.cpp) asks for transparent huge pages
// on large blocks, and only on those. Checked against the kernel's own record of each mapping:
// the "hg" flag (VM_HUGEPAGE, set by madvise(MADV_HUGEPAGE)) in /proc/self/smaps.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

namespace {

/// The VmFlags of the mapping that holds `address`, or "" when none does.
std::string vm_flags_at(std::uintptr_t address) {
  std::ifstream smaps("/proc/self/smaps");
  std::string line;
  bool inside = false;
  while (std::getline(smaps, line)) {
    std::uintptr_t begin = 0, end = 0;
    char dash = 0;
    std::istringstream header(line);
    if (header >> std::hex >> begin >> dash >> end && dash == '-') {
      inside = begin <= address && address < end;
    } else if (inside && line.rfind("VmFlags:", 0) == 0) {
      return line.substr(8) + " ";
    }
  }
  return "";
}

bool has_huge_page_advice(std::uintptr_t address) {
  return vm_flags_at(address).find(" hg ") != std::string::npos;
}

bool sanitized() {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  return true;
#else
  return false;
#endif
}

TEST(HugePages, LargeBlocksAreAdvisedSmallOnesAreNot) {
  if (sanitized()) GTEST_SKIP() << "operator new is the sanitizer's in this build";
  if (!std::filesystem::exists("/sys/kernel/mm/transparent_hugepage/enabled"))
    GTEST_SKIP() << "this kernel has no transparent huge pages";
  constexpr std::uintptr_t kHugePage = std::uintptr_t{2} << 20;
  const auto large = std::make_unique<std::uint8_t[]>(16u << 20);
  // The first whole huge page inside the block is advised.
  const auto first_page =
      (reinterpret_cast<std::uintptr_t>(large.get()) + kHugePage - 1) & ~(kHugePage - 1);
  EXPECT_TRUE(has_huge_page_advice(first_page));
  const auto small = std::make_unique<std::uint8_t[]>(64u << 10);
  EXPECT_FALSE(has_huge_page_advice(reinterpret_cast<std::uintptr_t>(small.get())));
}

}  // namespace
