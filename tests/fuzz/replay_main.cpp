// SPDX-License-Identifier: MIT
// Replays a corpus through a fuzz target without libFuzzer, so the normal (gcc) build runs every
// committed input as a test. Usage: replay [--corpus] DIR_OR_FILE... Fails when no input is found
// (an empty corpus must not pass), and names the input when the target crashes or aborts on it.
// --corpus (the ctest): also fail unless the target accepted some inputs and rejected others.
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);
// Present when a sanitizer runtime is linked: lets a sanitizer report name the input too.
extern "C" void __sanitizer_set_death_callback(void (*callback)()) __attribute__((weak));

namespace {

namespace fs = std::filesystem;

// The input being replayed, for the signal handler (a fixed buffer: no allocation there).
char g_current[4096] = "";

void write_stderr(const char* text) {
  std::size_t left = std::strlen(text);
  while (left > 0) {
    const ssize_t n = ::write(STDERR_FILENO, text, left);
    if (n <= 0) return;
    text += n;
    left -= static_cast<std::size_t>(n);
  }
}

extern "C" void report_crash(int signal_number) {
  write_stderr("fuzz replay: the target crashed (");
  write_stderr(strsignal(signal_number));
  write_stderr(") on input ");
  write_stderr(g_current);
  write_stderr("\n");
  std::signal(signal_number, SIG_DFL);
  std::raise(signal_number);
}

extern "C" void report_sanitizer_death() {
  write_stderr("fuzz replay: sanitizer report on input ");
  write_stderr(g_current);
  write_stderr("\n");
}

void install_crash_report() {
  for (const int s : {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL}) std::signal(s, report_crash);
  if (__sanitizer_set_death_callback != nullptr)
    __sanitizer_set_death_callback(report_sanitizer_death);
}

std::vector<fs::path> inputs_in(const std::vector<std::string>& args) {
  std::vector<fs::path> inputs;
  for (const std::string& arg : args) {
    if (fs::is_directory(arg)) {
      for (const auto& entry : fs::directory_iterator(arg))
        if (entry.is_regular_file()) inputs.push_back(entry.path());
    } else if (fs::is_regular_file(arg)) {
      inputs.emplace_back(arg);
    } else {
      std::fprintf(stderr, "fuzz replay: no such file or directory: %s\n", arg.c_str());
      inputs.clear();
      return inputs;
    }
  }
  std::sort(inputs.begin(), inputs.end());  // a stable order for reproducible logs
  return inputs;
}

std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  const bool whole_corpus = !args.empty() && args.front() == "--corpus";
  if (whole_corpus) args.erase(args.begin());
  const std::vector<fs::path> inputs = inputs_in(args);
  if (inputs.empty()) {
    std::fprintf(stderr, "usage: %s [--corpus] DIR_OR_FILE... (at least one input file)\n",
                 argv[0]);
    return 2;
  }
  install_crash_report();
  for (const fs::path& path : inputs) {
    std::snprintf(g_current, sizeof g_current, "%s", path.c_str());
    const std::string bytes = read_bytes(path);
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  }
  const bluenoise::fuzz::Tally& tally = bluenoise::fuzz::tally();
  std::printf("fuzz replay: %zu inputs (%zu accepted, %zu rejected), no finding\n", inputs.size(),
              tally.accepted, tally.rejected);
  if (whole_corpus && (tally.accepted == 0 || tally.rejected == 0)) {
    std::fprintf(stderr,
                 "fuzz replay: the corpus must hold inputs the target accepts and inputs "
                 "it rejects\n");
    return 1;
  }
  return 0;
}
