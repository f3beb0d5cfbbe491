// SPDX-License-Identifier: MIT
#include "test_support.h"

#include <cstdlib>
#include <string_view>

namespace bluenoise::testing {

std::filesystem::path shared_mesh_dir() {
  std::filesystem::path dir = BLUENOISE_MESH_DIR;
  if (const char* env = std::getenv("BLUENOISE_MESHES"); env != nullptr && *env != '\0') dir = env;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return {};
  return dir;
}

std::filesystem::path shared_mesh(const std::string& file) { return shared_mesh_dir() / file; }

bool shared_meshes_required() {
  const char* env = std::getenv("BLUENOISE_REQUIRE_MESHES");
  return env != nullptr && *env != '\0' && std::string_view(env) != "0";
}

std::filesystem::path bluenoise_binary() {
  const char* env = std::getenv("BLUENOISE_BIN");
  return env != nullptr && *env != '\0' ? std::filesystem::path(env)
                                        : std::filesystem::path(BLUENOISE_BIN_DEFAULT);
}

std::filesystem::path source_dir() { return BLUENOISE_SOURCE_DIR; }

}  // namespace bluenoise::testing

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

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

std::map<std::string, std::string> validate_json_schema(
    const std::filesystem::path& schema, const std::vector<std::filesystem::path>& files) {
  const auto out = std::filesystem::temp_directory_path() /
                   ("bluenoise-schema-" + std::to_string(::getpid()) + ".txt");
  // Appended piece by piece: GCC 12 -O3 warns (-Wrestrict, a false positive) on " " + string.
  std::string cmd = "python3 ";
  cmd += quoted(source_dir() / "tests" / "validate_json_schema.py");
  cmd.append(1, ' ').append(quoted(schema));
  for (const auto& file : files) cmd.append(1, ' ').append(quoted(file));
  cmd.append(" >").append(quoted(out));
  const int status = std::system(cmd.c_str());
  const std::string text = read_file(out);
  std::filesystem::remove(out);
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == 3 || code == 127) {
    throw std::runtime_error(
        "python3-jsonschema is needed to check the JSON Schemas in config/: install it with "
        "`apt-get install python3-jsonschema` (it is listed in scripts/build-packages.txt, which "
        "scripts/install-deps.sh installs)");
  }
  if (code != 0 && code != 1)
    throw std::runtime_error("tests/validate_json_schema.py failed (exit " + std::to_string(code) +
                             "); see its stderr above");
  std::map<std::string, std::string> verdicts;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    const auto space = line.find(' ');
    if (space == std::string::npos) continue;
    const std::string verdict = line.substr(0, space);
    std::string rest = line.substr(space + 1);
    std::string file = rest, detail;
    for (const auto& candidate : files) {  // paths may contain ": ", so match the known names
      const std::string name = candidate.string();
      if (rest.rfind(name, 0) == 0 && (rest.size() == name.size() || rest[name.size()] == ':')) {
        file = name;
        detail = rest.size() > name.size() + 2 ? rest.substr(name.size() + 2) : "";
        break;
      }
    }
    verdicts[file] = detail.empty() ? verdict : verdict + ": " + detail;
  }
  if (verdicts.size() != files.size())
    throw std::runtime_error("tests/validate_json_schema.py gave " +
                             std::to_string(verdicts.size()) + " verdicts for " +
                             std::to_string(files.size()) + " files:\n" + text);
  return verdicts;
}

}  // namespace bluenoise::testing
