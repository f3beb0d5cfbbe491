// SPDX-License-Identifier: MIT
#include "bluenoise/service/process_resources.h"

#include <sys/resource.h>

namespace bluenoise {

std::size_t peak_rss_bytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<std::size_t>(usage.ru_maxrss) * 1024;
}

}  // namespace bluenoise
