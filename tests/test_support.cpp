// SPDX-License-Identifier: MIT
#include "test_support.h"

#include <cstdlib>

namespace bluenoise::testing {

std::filesystem::path shared_mesh_dir() {
  std::filesystem::path dir = BLUENOISE_MESH_DIR;
  if (const char* env = std::getenv("BLUENOISE_MESHES"); env != nullptr && *env != '\0') dir = env;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return {};
  return dir;
}

std::filesystem::path shared_mesh(const std::string& file) { return shared_mesh_dir() / file; }

std::filesystem::path bluenoise_binary() {
  const char* env = std::getenv("BLUENOISE_BIN");
  return env != nullptr && *env != '\0' ? std::filesystem::path(env)
                                        : std::filesystem::path(BLUENOISE_BIN_DEFAULT);
}

}  // namespace bluenoise::testing

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "cli_runner.h"

namespace bluenoise::testing {

std::string quoted(const std::filesystem::path& p) {
  std::string out = "'";
  for (char c : p.string()) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::filesystem::path fresh_temp_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("bluenoise-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

CommandResult run_bluenoise(const std::string& args, int timeout_s) {
  const auto err = std::filesystem::temp_directory_path() /
                   ("bluenoise-stderr-" + std::to_string(::getpid()) + ".txt");
  const std::string cmd = "timeout -s KILL " + std::to_string(timeout_s) + " " +
                          quoted(bluenoise_binary()) + " " + args + " 2>" + quoted(err) +
                          " >/dev/null";
  const int status = std::system(cmd.c_str());
  CommandResult r;
  r.stderr_text = read_file(err);
  std::filesystem::remove(err);
  if (WIFEXITED(status)) {
    r.exit_code = WEXITSTATUS(status);  // timeout -s KILL reports 137 through the shell
  } else if (WIFSIGNALED(status)) {
    r.exit_code = 128 + WTERMSIG(status);
  }
  return r;
}

}  // namespace bluenoise::testing
