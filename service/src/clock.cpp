// SPDX-License-Identifier: MIT
#include "bluenoise/service/clock.h"

#include <chrono>

namespace bluenoise::service {

double SystemClock::now() const {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace bluenoise::service
