// SPDX-License-Identifier: MIT
// Faults below the service, on real file systems and real processes:
// a small tmpfs mounted over the output root or the whole spool (real ENOSPC, and the
// min_free_bytes floor), write/fsync failures injected with libfiu (fiu-run / fiu-ctrl), and
// broken meshes (truncated real meshes, NaN/Inf coordinates, over max_input_bytes, replaced
// between jobs) submitted to one service together with good jobs.
//
// Mounting needs root (CAP_SYS_ADMIN); libfiu needs the Debian packages fiu-utils and
// libfiu-dev. Tests that cannot have them are skipped with a message that says so.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "bluenoise/service/sha256.h"
#include "cli_runner.h"
#include "service_harness.h"
#include "test_support.h"

namespace bluenoise::testing {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Strings = std::vector<std::string>;

constexpr std::uint64_t kKiB = 1024;
constexpr std::uint64_t kMiB = 1024 * 1024;

void write_bytes(const fs::path& p, const std::string& contents) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << contents;
  out.close();
  ASSERT_TRUE(out) << "cannot write " << p;
}

struct Captured {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

/// Runs a shell command, capturing its output (healthcheck prints its verdict on stdout).
Captured run_shell(const std::string& command) {
  const fs::path out =
      fs::temp_directory_path() / ("bluenoise-faults-out-" + std::to_string(::getpid()) + ".txt");
  const int status = std::system((command + " >" + quoted(out) + " 2>&1").c_str());
  Captured c;
  c.output = read_file(out);
  fs::remove(out);
  c.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return c;
}

std::uint64_t free_bytes(const fs::path& dir) {
  struct statvfs st {};
  if (::statvfs(dir.c_str(), &st) != 0) return 0;
  return static_cast<std::uint64_t>(st.f_bavail) * st.f_frsize;
}

/// A tmpfs of `bytes` mounted over `dir` for the lifetime of the object; unmounted (lazily if
/// busy) on destruction, so a failing test never leaves a mount behind.
class TmpfsMount {
 public:
  TmpfsMount(fs::path dir, std::uint64_t bytes) : dir_(std::move(dir)) {
    if (::geteuid() != 0) {
      error_ = "not root (mount needs CAP_SYS_ADMIN)";
      return;
    }
    const Captured c = run_shell("mount -t tmpfs -o size=" + std::to_string(bytes) +
                                 ",mode=0755 bluenoise-faults " + quoted(dir_));
    mounted_ = c.exit_code == 0;
    if (!mounted_)
      error_ = "mount -t tmpfs failed (" + std::to_string(c.exit_code) + "): " + c.output;
  }
  ~TmpfsMount() {
    if (!mounted_) return;
    if (run_shell("umount " + quoted(dir_)).exit_code != 0) run_shell("umount -l " + quoted(dir_));
  }
  TmpfsMount(const TmpfsMount&) = delete;
  TmpfsMount& operator=(const TmpfsMount&) = delete;

  [[nodiscard]] bool mounted() const { return mounted_; }
  [[nodiscard]] const std::string& error() const { return error_; }
  /// Space returns (or shrinks) without touching the files: mount -o remount,size=.
  bool resize(std::uint64_t bytes) {
    return run_shell("mount -o remount,size=" + std::to_string(bytes) + " " + quoted(dir_))
               .exit_code == 0;
  }

 private:
  fs::path dir_;
  bool mounted_ = false;
  std::string error_;
};

#define REQUIRE_TMPFS(mount)                                                              \
  do {                                                                                    \
    if (!(mount).mounted())                                                               \
      GTEST_SKIP() << "cannot mount a tmpfs for the disk-full test: " << (mount).error(); \
  } while (0)

/// Fills the file system of `dir` with `file` until ENOSPC; returns the bytes written.
std::uint64_t fill_until_full(const fs::path& file) {
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return 0;
  const std::string chunk(4096, 'x');
  std::uint64_t written = 0;
  for (;;) {
    const ssize_t n = ::write(fd, chunk.data(), chunk.size());
    if (n <= 0) break;
    written += static_cast<std::uint64_t>(n);
  }
  ::close(fd);
  return written;
}

/// Drops a job into inbox/ through a dot-file in inbox/ itself (the service ignores dot-files):
/// staged on the same file system, which the harness's staging folder is not once the spool is a
/// mount of its own. Returns the staged path; publish() renames it in.
fs::path stage_in_inbox(const ServiceHarness& h, const json& job) {
  const std::string name = job.at("job_id").get<std::string>() + ".json";
  const fs::path staged = h.dir("inbox") / ("." + name + ".staged");
  write_bytes(staged, job.dump(2) + "\n");
  return staged;
}
void publish(const ServiceHarness& h, const fs::path& staged) {
  std::string name = staged.filename().string();
  name = name.substr(1, name.size() - 1 - std::string(".staged").size());
  std::error_code ec;
  fs::rename(staged, h.dir("inbox") / name, ec);
  ASSERT_FALSE(ec) << "cannot rename " << staged << " into inbox/: " << ec.message();
}

bool wait_until_serving(ServiceHarness& h) {
  return h.wait_for([&] { return h.log_has("serving") && fs::exists(h.dir("status.json")); }, 30,
                    "the service to start (log event 'serving' and status.json)");
}

/// The log events `event` for job file `name`.
std::vector<json> events_of(const ServiceHarness& h, const std::string& event,
                            const std::string& name) {
  std::vector<json> found;
  for (const json& e : h.log_events())
    if (!e.is_discarded() && e.value("event", "") == event && e.value("job", "") == name)
      found.push_back(e);
  return found;
}

/// `bluenoise sample` bytes for the same mesh, N and seed: what a job must write.
std::string reference_samples(const ServiceHarness& h, const std::string& mesh, std::size_t n,
                              std::uint64_t seed) {
  const fs::path out = h.root() / ("reference-" + std::to_string(n) + "-" + std::to_string(seed) +
                                   "-" + fs::path(mesh).stem().string() + ".ply");
  const CommandResult r =
      run_bluenoise("sample " + quoted(h.input_root() / mesh) + " -n " + std::to_string(n) +
                    " --seed " + std::to_string(seed) + " -o " + quoted(out));
  EXPECT_EQ(r.exit_code, 0) << r.stderr_text;
  return read_file(out);
}

/// A succeeded job: done/, its result lists the samples with the right size and sha256, and the
/// bytes are the CLI's.
void expect_succeeded_with(const ServiceHarness& h, const std::string& id,
                           const std::string& reference) {
  const std::string name = id + ".json";
  EXPECT_EQ(h.locations(name), Strings{"done"}) << name << "\n" << h.spool_summary();
  const json r = h.result(name);
  ASSERT_TRUE(r.is_object()) << name << ": no readable result";
  EXPECT_EQ(r.value("status", ""), "succeeded") << name << ": " << r.dump();
  const std::string bytes = read_file(h.output_root() / id / "samples.ply");
  EXPECT_TRUE(bytes == reference) << name << ": samples (" << bytes.size()
                                  << " bytes) differ from `bluenoise sample` (" << reference.size()
                                  << " bytes)";
  ASSERT_TRUE(r["outputs"].is_array() && r["outputs"].size() == 1) << r.dump();
  EXPECT_EQ(r["outputs"][0].value("bytes", std::uint64_t{0}), bytes.size()) << name;
  EXPECT_EQ(r["outputs"][0].value("sha256", ""), service::sha256_hex(bytes)) << name;
}

/// Paths below `dir` that are write_atomic temp files (".<name>.tmp-<pid>-<n>").
Strings temp_files_below(const fs::path& dir) {
  Strings temps;
  for (const std::string& f : list_files_below(dir))
    if (f.find(".tmp-") != std::string::npos) temps.push_back(f);
  return temps;
}

Captured healthcheck(const ServiceHarness& h) {
  return run_shell(quoted(bluenoise_binary()) + " healthcheck --spool " + quoted(h.spool()));
}

json status_of(const ServiceHarness& h) { return read_json(h.dir("status.json")); }

/// Polls `condition` every 50 ms for up to `timeout_s`. For waits after the harness's own
/// service has exited (its wait_for() then fails at once by design).
bool poll_for(const std::function<bool()>& condition, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!condition()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Disk full for real (item 3).

TEST(DiskFull, RealEnospcOnTheOutputFileSystemDefersTheJobUntilSpaceReturns) {
  ServiceHarness h("faults-enospc");
  h.generate_mesh("cube", "cube.ply");
  const std::string big = reference_samples(h, "cube.ply", 600, 3);   // ~18 KB
  const std::string small = reference_samples(h, "cube.ply", 40, 4);  // ~1 KB
  TmpfsMount mount(h.output_root(), 12 * kKiB);
  REQUIRE_TMPFS(mount);
  ASSERT_GT(big.size(), free_bytes(h.output_root())) << "the big output must not fit";
  // min_free_bytes 0: no floor, so only the real ENOSPC of the write can stop the job.
  h.config()["min_free_bytes"] = 0;
  h.config()["backoff_initial_s"] = 0.3;
  h.config()["backoff_max_s"] = 0.6;
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  h.submit(make_job("big", "cube.ply", 600, 3));
  ASSERT_TRUE(h.wait_for([&] { return events_of(h, "job_deferred", "big.json").size() >= 2; }, 60,
                         "two deferrals of big.json"));
  for (const json& e : events_of(h, "job_deferred", "big.json")) {
    EXPECT_EQ(e.value("code", ""), "disk_full") << e.dump();
    EXPECT_NE(e.value("message", "").find("big/samples.ply"), std::string::npos) << e.dump();
    EXPECT_NE(e.value("message", "").find("disk full"), std::string::npos) << e.dump();
  }
  // A job that fits is still served meanwhile (it may itself meet ENOSPC once when it writes
  // while a big attempt holds the space, and then succeed on its retry).
  h.submit(make_job("small", "cube.ply", 40, 4));
  ASSERT_TRUE(h.wait_for_terminal({"small.json"}, 60));
  expect_succeeded_with(h, "small", small);

  // While short of space: retryable, never terminal, never published, no result.
  EXPECT_EQ(h.terminal_folder("big.json"), "");
  EXPECT_FALSE(entry_exists(h.result_path("big.json")));
  EXPECT_FALSE(entry_exists(h.output_root() / "big" / "samples.ply"));
  EXPECT_TRUE(events_of(h, "job_failed", "big.json").empty());
  // status.json: the heartbeat measures the tight space; disk_low is defined by min_free_bytes
  // (README, Observability), which is 0 here, so it stays false and healthcheck stays healthy
  // although every big write fails: the documented behaviour, reported as a gap.
  // (status.json is a heartbeat: wait for one written after the second deferral.)
  ASSERT_TRUE(h.wait_for([&] { return status_of(h)["processed"].value("deferred", 0) >= 2; }, 10,
                         "status.json to count the deferrals"));
  const json status = status_of(h);
  ASSERT_TRUE(status.is_object());
  EXPECT_LT(status["conditions"].value("free_bytes_output", std::uint64_t{1} << 40), big.size())
      << status.dump();
  EXPECT_FALSE(status["conditions"].value("disk_low", true)) << status.dump();
  const Captured health = healthcheck(h);
  EXPECT_EQ(health.exit_code, 0) << health.output;

  ASSERT_TRUE(mount.resize(1 * kMiB)) << "remount with more space";
  ASSERT_TRUE(h.wait_for_terminal({"big.json"}, 60));
  expect_succeeded_with(h, "big", big);
  const std::size_t deferrals = events_of(h, "job_deferred", "big.json").size();
  EXPECT_EQ(h.result("big.json").value("attempt", 0), static_cast<int>(deferrals) + 1);
  EXPECT_EQ(temp_files_below(h.output_root()), Strings{}) << "no temp file left by failed writes";
  EXPECT_EQ(list_files_below(h.output_root()), (Strings{"big/samples.ply", "small/samples.ply"}));
  EXPECT_EQ(list_dir(h.dir("deferred")), Strings{});
  // The work folder goes right after the move to done/.
  EXPECT_TRUE(h.wait_for([&] { return !entry_exists(h.dir("work/big.json")); }, 10,
                         "work/big.json to be removed after the commit"));
  EXPECT_EQ(h.stop(SIGTERM), 0);
  std::printf("[ figures ] big.json deferred %zu times on ENOSPC, then committed once\n",
              deferrals);
}

TEST(DiskFull, BelowMinFreeBytesOnTheOutputDefersBeforeRunningAndHealthcheckSaysDiskLow) {
  ServiceHarness h("faults-min-free");
  h.generate_mesh("cube", "cube.ply");
  const std::string reference = reference_samples(h, "cube.ply", 300, 5);
  TmpfsMount mount(h.output_root(), 1 * kMiB);
  REQUIRE_TMPFS(mount);
  h.config()["min_free_bytes"] = 2 * kMiB;
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  json status = status_of(h);
  ASSERT_TRUE(status.is_object());
  EXPECT_TRUE(status["conditions"].value("disk_low", false)) << status.dump();
  EXPECT_LE(status["conditions"].value("free_bytes_output", std::uint64_t{1} << 40), 1 * kMiB);
  EXPECT_EQ(status["conditions"].value("min_free_bytes", std::uint64_t{0}), 2 * kMiB);
  Captured health = healthcheck(h);
  EXPECT_EQ(health.exit_code, 1) << health.output;
  EXPECT_NE(health.output.find("unhealthy: disk low"), std::string::npos) << health.output;

  h.submit(make_job("floor", "cube.ply", 300, 5));
  ASSERT_TRUE(h.wait_for([&] { return events_of(h, "job_deferred", "floor.json").size() >= 2; }, 30,
                         "two deferrals of floor.json"));
  const json first = events_of(h, "job_deferred", "floor.json").front();
  EXPECT_EQ(first.value("code", ""), "disk_full") << first.dump();
  EXPECT_NE(first.value("message", "").find("below min_free_bytes"), std::string::npos)
      << first.dump();
  EXPECT_TRUE(events_of(h, "job_stage", "floor.json").empty())
      << "the free-space check comes before the mesh is read: no stage ran";
  const json marker = read_json(h.dir("work/floor.json/attempt-1/deferred.json"));
  ASSERT_TRUE(marker.is_object()) << "attempt-1 is marked deferred, not counted as a crash";
  EXPECT_EQ(marker["error"].value("code", ""), "disk_full") << marker.dump();
  EXPECT_TRUE(marker["error"].value("retryable", false)) << marker.dump();
  EXPECT_EQ(h.terminal_folder("floor.json"), "");
  EXPECT_FALSE(entry_exists(h.result_path("floor.json")));
  EXPECT_FALSE(entry_exists(h.output_root() / "floor"));

  ASSERT_TRUE(mount.resize(4 * kMiB)) << "remount above min_free_bytes";
  ASSERT_TRUE(h.wait_for_terminal({"floor.json"}, 30));
  expect_succeeded_with(h, "floor", reference);
  EXPECT_EQ(h.result("floor.json").value("attempt", 0),
            static_cast<int>(events_of(h, "job_deferred", "floor.json").size()) + 1);
  ASSERT_TRUE(h.wait_for([&] { return !status_of(h)["conditions"].value("disk_low", true); }, 10,
                         "status.json to report disk_low false after the remount"));
  health = healthcheck(h);
  EXPECT_EQ(health.exit_code, 0) << health.output;
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

/// A `bluenoise serve` child (or one under fiu-run) started by this file, with stderr appended
/// to the harness's log so that h.log_has() and h.wait_for() see it. The harness starts one
/// service per test; this is for a restart and for a command prefix.
class ExtraService {
 public:
  ExtraService(std::vector<std::string> argv, fs::path log, bool under_fiu = false) {
    std::vector<char*> args;
    for (std::string& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ != 0) return;
    if (under_fiu) {
      // An ASan build must tolerate the fiu preload libraries ahead of its runtime.
      const char* asan = std::getenv("ASAN_OPTIONS");
      const std::string options =
          std::string(asan ? asan : "") + ":verify_asan_link_order=0:detect_leaks=0";
      ::setenv("ASAN_OPTIONS", options.c_str(), 1);
    }
    exec_logged_child(parent, log.c_str(), args.data());
  }
  ~ExtraService() {
    if (alive()) ::kill(pid_, SIGKILL);
    if (pid_ > 0 && !exit_code_) ::waitpid(pid_, nullptr, 0);
  }
  ExtraService(const ExtraService&) = delete;
  ExtraService& operator=(const ExtraService&) = delete;

  [[nodiscard]] pid_t pid() const { return pid_; }
  [[nodiscard]] std::optional<int> exit_code() const { return exit_code_; }
  bool alive() {
    if (pid_ <= 0 || exit_code_) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == 0) return true;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return false;
  }

 private:
  pid_t pid_ = -1;
  std::optional<int> exit_code_;
};

Strings serve_argv(const ServiceHarness& h) { return serve_command(h.spool(), h.config_path()); }

// A full spool at claim time (claim.json cannot be written) defers the job without counting
// an attempt, and the service keeps running (docs/design.md §5: disk full is transient).
TEST(DiskFull, FullSpoolAtClaimDefersTheJobAndTheServiceKeepsRunning) {
  ServiceHarness h("faults-spool-full");
  h.generate_mesh("cube", "cube.ply");
  const std::string reference = reference_samples(h, "cube.ply", 200, 6);
  TmpfsMount mount(h.spool(), 256 * kKiB);
  REQUIRE_TMPFS(mount);
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  const fs::path staged = stage_in_inbox(h, make_job("full", "cube.ply", 200, 6));
  const fs::path filler = h.spool() / "filler.bin";
  ASSERT_GT(fill_until_full(filler), 0u);
  ASSERT_LT(free_bytes(h.spool()), 4096u) << "the spool must be full";
  publish(h, staged);

  const bool deferred = h.wait_for(
      [&] { return !events_of(h, "job_deferred", "full.json").empty(); }, 20,
      "full.json to be deferred while the spool is full (docs/design.md §5: disk full is "
      "transient), with the service still running");
  EXPECT_EQ(h.terminal_folder("full.json"), "") << "never terminal while the spool is full";
  if (!deferred && !h.alive()) {
    // What the exit costs: a supervisor restarts the service on the still-full spool.
    for (int restart = 1; restart <= 2; ++restart) {
      const CommandResult r = run_bluenoise(
          "serve --spool " + quoted(h.spool()) + " --config " + quoted(h.config_path()), 30);
      std::printf("[ faults  ] restart %d on the full spool exited %d\n", restart, r.exit_code);
    }
  }
  fs::remove(filler);
  std::optional<ExtraService> restarted;
  if (!h.alive()) restarted.emplace(serve_argv(h), h.log_path());
  const bool settled = poll_for(
      [&] {
        return !h.terminal_folder("full.json").empty() && entry_exists(h.result_path("full.json"));
      },
      30);
  ASSERT_TRUE(settled) << "full.json never settled after space returned\n"
                       << h.spool_summary() << h.log_tail();
  EXPECT_EQ(h.terminal_folder("full.json"), "done")
      << "a good job must not be failed because the spool was full: " << h.result("full.json");
  if (h.terminal_folder("full.json") == "done") expect_succeeded_with(h, "full", reference);
}

// The spool fills up while a job runs: the result cannot be committed nor the deferral marker
// written; the job is still handed back to deferred/ and commits once space returns.
TEST(DiskFull, SpoolFillingUpDuringAJobDefersItAndItCommitsWhenSpaceReturns) {
  ServiceHarness h("faults-spool-commit");
  h.generate_mesh("cube", "cube.ply");
  const std::string reference = reference_samples(h, "cube.ply", 600, 7);
  TmpfsMount mount(h.spool(), 256 * kKiB);
  REQUIRE_TMPFS(mount);
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  publish(h, stage_in_inbox(h, make_job("late", "cube.ply", 600, 7)));
  ASSERT_TRUE(h.wait_for([&] { return !events_of(h, "job_started", "late.json").empty(); }, 30,
                         "job_started for late.json"));
  // The run takes most of a second (classification); the spool is full well before the commit.
  const fs::path filler = h.spool() / "filler.bin";
  ASSERT_GT(fill_until_full(filler), 0u);
  ASSERT_TRUE(h.wait_for(
      [&] {
        return h.log_has("commit_failed", "late.json") || h.log_has("job_deferred", "late.json") ||
               !h.terminal_folder("late.json").empty();
      },
      30, "the commit of late.json to meet the full spool"));
  ASSERT_EQ(h.terminal_folder("late.json"), "")
      << "late.json committed before the spool was full: this test's timing assumption failed";
  EXPECT_FALSE(entry_exists(h.result_path("late.json"))) << "nothing half-committed";
  fs::remove(filler);
  const bool finished = h.wait_for(
      [&] { return !h.terminal_folder("late.json").empty(); }, 8,
      "late.json to be retried and committed once the spool has space again (backoff <= 1 s)");
  EXPECT_TRUE(finished) << "defer_failed logged: " << h.log_has("defer_failed", "late.json")
                        << "; locations: " << ::testing::PrintToString(h.locations("late.json"));
  if (finished) expect_succeeded_with(h, "late", reference);
  EXPECT_TRUE(h.alive());
}

// config/README.md: "Below this many free bytes on the output or spool filesystem, jobs are
// deferred (disk_full)" -- the spool counts too.
TEST(DiskFull, SpoolBelowMinFreeBytesDefersJobs) {
  ServiceHarness h("faults-spool-floor");
  h.generate_mesh("cube", "cube.ply");
  const std::string reference = reference_samples(h, "cube.ply", 150, 8);
  TmpfsMount mount(h.spool(), 1 * kMiB);
  REQUIRE_TMPFS(mount);
  h.config()["min_free_bytes"] = 2 * kMiB;  // the output root (the test's disk) has far more
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  const json status = status_of(h);
  EXPECT_TRUE(status["conditions"].value("disk_low", false)) << status.dump();
  EXPECT_LE(status["conditions"].value("free_bytes_spool", std::uint64_t{1} << 40), 1 * kMiB);
  const Captured health = healthcheck(h);
  EXPECT_EQ(health.exit_code, 1) << health.output;

  publish(h, stage_in_inbox(h, make_job("spool-floor", "cube.ply", 150, 8)));
  ASSERT_TRUE(h.wait_for(
      [&] {
        return !events_of(h, "job_deferred", "spool-floor.json").empty() ||
               !h.terminal_folder("spool-floor.json").empty();
      },
      30, "spool-floor.json to be deferred (or, wrongly, finished)"));
  EXPECT_EQ(h.terminal_folder("spool-floor.json"), "")
      << "the spool is below min_free_bytes: the job must be deferred, not run";
  ASSERT_TRUE(mount.resize(8 * kMiB));
  ASSERT_TRUE(h.wait_for_terminal({"spool-floor.json"}, 30));
  expect_succeeded_with(h, "spool-floor", reference);
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

// ---------------------------------------------------------------------------------------------
// Injected write/fsync failures (libfiu).

constexpr const char* kFiuRun = "/usr/bin/fiu-run";
constexpr const char* kFiuPosixPreload = "/usr/lib/fiu/fiu_posix_preload.so";

// fiu-run's LD_PRELOAD wrappers and the sanitizers' interceptors cannot be combined.
#define REQUIRE_LIBFIU()                                                                 \
  do {                                                                                   \
    if (kSanitized)                                                                      \
      GTEST_SKIP() << "libfiu (LD_PRELOAD) cannot run under a sanitizer build; the "     \
                   << "release build runs these tests";                                  \
    if (!fs::exists(kFiuRun) || !fs::exists(kFiuPosixPreload))                           \
      GTEST_SKIP() << "libfiu is not installed (" << kFiuRun << ", " << kFiuPosixPreload \
                   << "): apt-get install fiu-utils libfiu-dev";                         \
  } while (0)

/// `fiu-run -x -f CTRL bluenoise serve ...`: the POSIX failure points, remote-controlled
/// through the FIFOs CTRL-<pid>.{in,out}.
Strings fiu_serve_argv(const ServiceHarness& h, const fs::path& ctrl) {
  Strings argv = {kFiuRun, "-x", "-f", ctrl.string()};
  for (const std::string& a : serve_argv(h)) argv.push_back(a);
  return argv;
}

/// Sends one libfiu remote-control command ("enable name=...,onetime") to the service.
Captured arm_fault(const fs::path& ctrl, pid_t pid, const std::string& command) {
  return run_shell("fiu-ctrl -f " + quoted(ctrl) + " -c '" + command + "' " + std::to_string(pid));
}

/// The harness configuration for fiu tests: one job at a time and no periodic fsync (heartbeat,
/// stale check), so that the next fsync/write after arming a fault is the one the test means.
void quiet_config(ServiceHarness& h) {
  h.config()["max_concurrent_jobs"] = 1;
  h.config()["heartbeat_interval_s"] = 60;
  h.config()["stale_check_interval_s"] = 60;
  h.config()["backoff_initial_s"] = 0.5;
  write_bytes(h.config_path(), h.config().dump(2) + "\n");
}

struct InjectedFault {
  std::string id;       // job id
  std::string command;  // fiu-ctrl command, armed once the job has started
  std::string code;     // expected code of the deferral; "" = the job must succeed at once
  std::string message;  // expected in the deferral's message
};

TEST(InjectedIo, AFailedOutputWriteOrFsyncIsNeverTrustedAndTheRetryRewritesTheFile) {
  REQUIRE_LIBFIU();
  ServiceHarness h("faults-fiu");
  h.generate_mesh("cube", "cube.ply");
  // The fault is armed from outside (fiu-ctrl) after "job_started", so the job must outlast the
  // arming by far: ~1 s of sampling (N = 1000 took ~60 ms, and under CI load the write came
  // before the arming).
  constexpr std::size_t kN = 10000;
  const std::string reference = reference_samples(h, "cube.ply", kN, 9);
  // Between "job_started" and the output write, the only fsync/write calls are the job's own
  // (quiet_config), and the output folders exist already (creating one would fsync its parent
  // first).
  quiet_config(h);
  const std::vector<InjectedFault> faults = {
      {"fsync-eio", "enable name=posix/io/sync/fsync,failinfo=5,onetime", "io_error",
       "cannot fsync"},
      {"write-eio", "enable name=posix/io/rw/write,failinfo=5,onetime", "io_error", "cannot write"},
      {"write-enospc", "enable name=posix/io/rw/write,failinfo=28,onetime", "disk_full",
       "disk full"},
      // A short write (fewer bytes than asked): the write loop must finish the file itself.
      {"short-write", "enable name=posix/io/rw/write/reduce,onetime", "", ""},
  };
  const fs::path ctrl = h.root() / "fiu-ctrl";
  ExtraService service(fiu_serve_argv(h, ctrl), h.log_path(), true);
  ASSERT_TRUE(h.wait_for([&] { return h.log_has("serving") || !service.alive(); }, 30,
                         "the service under fiu-run to start"));
  ASSERT_TRUE(service.alive()) << h.log_tail();
  h.make_layout();

  int injected = 0;
  for (const InjectedFault& f : faults) {
    const std::string name = f.id + ".json";
    fs::create_directories(h.output_root() / f.id);
    h.submit(make_job(f.id, "cube.ply", kN, 9));
    ASSERT_TRUE(
        h.wait_for([&] { return !events_of(h, "job_started", name).empty() || !service.alive(); },
                   30, "job_started for " + name));
    const Captured armed = arm_fault(ctrl, service.pid(), f.command);
    ASSERT_EQ(armed.exit_code, 0) << f.command << ": " << armed.output;
    ++injected;
    ASSERT_TRUE(h.wait_for(
        [&] {
          return !events_of(h, "job_deferred", name).empty() ||
                 !events_of(h, "job_committed", name).empty() || !service.alive();
        },
        30, "the first outcome of " + name));
    ASSERT_TRUE(service.alive()) << h.log_tail();
    if (!f.code.empty()) {
      const std::vector<json> deferrals = events_of(h, "job_deferred", name);
      ASSERT_EQ(deferrals.size(), 1u) << f.id << ": the failed attempt must not commit\n"
                                      << h.log_tail();
      EXPECT_EQ(deferrals[0].value("code", ""), f.code) << deferrals[0].dump();
      EXPECT_EQ(deferrals[0].value("attempt", 0), 1);
      const std::string message = deferrals[0].value("message", "");
      EXPECT_NE(message.find(f.message), std::string::npos) << message;
      EXPECT_NE(message.find(f.id + "/samples.ply"), std::string::npos) << message;
      // Not published: the rename comes after the fsync (the retry is >= 0.5 s away).
      EXPECT_FALSE(entry_exists(h.output_root() / f.id / "samples.ply")) << f.id;
      EXPECT_FALSE(entry_exists(h.result_path(name))) << f.id;
    }
    ASSERT_TRUE(h.wait_for_terminal({name}, 30));
    expect_succeeded_with(h, f.id, reference);
    EXPECT_EQ(h.result(name).value("attempt", 0), f.code.empty() ? 1 : 2) << f.id;
    // (job_committed is logged just after the move to done/.)
    EXPECT_TRUE(h.wait_for([&] { return !events_of(h, "job_committed", name).empty(); }, 10,
                           "job_committed for " + name));
    EXPECT_EQ(events_of(h, "job_committed", name).size(), 1u) << f.id;
    EXPECT_EQ(temp_files_below(h.output_root() / f.id), Strings{}) << f.id;
  }
  EXPECT_TRUE(service.alive());
  std::printf("[ figures ] %zu jobs, %d faults injected, 0 lost, 0 committed twice\n",
              faults.size(), injected);
}

// An fsync failure outside a job's own output (the claim's directory fsync) defers that job;
// the service and the jobs beside it keep going (docs/design.md §5: I/O errors are transient).
TEST(InjectedIo, AFailedFsyncWhileClaimingDoesNotStopTheService) {
  REQUIRE_LIBFIU();
  ServiceHarness h("faults-fiu-claim");
  h.generate_mesh("cube", "cube.ply");
  const std::string reference = reference_samples(h, "cube.ply", 150, 10);
  quiet_config(h);
  const fs::path ctrl = h.root() / "fiu-ctrl";
  ExtraService service(fiu_serve_argv(h, ctrl), h.log_path(), true);
  ASSERT_TRUE(h.wait_for([&] { return h.log_has("serving") || !service.alive(); }, 30,
                         "the service under fiu-run to start"));
  ASSERT_TRUE(service.alive()) << h.log_tail();
  // Idle and quiet: the next fsync is the claim's directory fsync.
  const Captured armed =
      arm_fault(ctrl, service.pid(), "enable name=posix/io/sync/fsync,failinfo=5,onetime");
  ASSERT_EQ(armed.exit_code, 0) << armed.output;
  h.submit(make_job("claim-fsync", "cube.ply", 150, 10));
  h.wait_for([&] { return !h.terminal_folder("claim-fsync.json").empty() || !service.alive(); }, 30,
             "claim-fsync.json to settle (or the service to exit)");
  EXPECT_TRUE(service.alive()) << "the service exited with code "
                               << service.exit_code().value_or(-1) << " after one failed fsync\n"
                               << h.spool_summary() << h.log_tail(5);
  if (service.alive()) {
    ASSERT_TRUE(h.wait_for_terminal({"claim-fsync.json"}, 30));
    expect_succeeded_with(h, "claim-fsync", reference);
  }
}

// ---------------------------------------------------------------------------------------------
// Mesh faults (item 4). test_service.cpp covers the broken files of ../shared/meshes; these are
// good meshes broken here.

struct MeshCase {
  std::string file;  // relative to the input root
  std::string code;  // expected error.code; "" = must succeed like `bluenoise sample`
  std::string reference;
};

/// Truncated copies of `source` at 0 bytes, 1 byte, 10 %, 50 % and 99 % of its length.
std::vector<std::pair<std::string, std::size_t>> truncations(const std::string& stem,
                                                             const std::string& ext,
                                                             std::size_t size) {
  return {{stem + "-0b" + ext, 0},
          {stem + "-1b" + ext, 1},
          {stem + "-10pc" + ext, size / 10},
          {stem + "-50pc" + ext, size / 2},
          {stem + "-99pc" + ext, size * 99 / 100}};
}

std::string tetrahedron_off(const std::string& first_vertex) {
  return "OFF\n4 4 0\n" + first_vertex +
         "\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
}
std::string tetrahedron_obj(const std::string& first_vertex) {
  return "v " + first_vertex + "\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
}
/// Binary little-endian PLY tetrahedron whose first vertex has a quiet NaN as x.
std::string tetrahedron_ply_with_nan() {
  std::string out =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float "
      "y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n";
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float v[4][3] = {{nan, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  out.append(reinterpret_cast<const char*>(v), sizeof v);
  const std::int32_t f[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  for (const auto& face : f) {
    out.push_back(3);
    out.append(reinterpret_cast<const char*>(face), sizeof face);
  }
  return out;
}

/// Submits all cases (with good jobs before and among them), waits, and checks each one: bad
/// ones in failed/ with the code and a message naming the file, good ones equal to the CLI.
void run_mesh_cases(ServiceHarness& h, const std::vector<MeshCase>& cases) {
  Strings names;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const std::string id = "mesh-" + std::to_string(i);
    h.submit(make_job(id, cases[i].file, 150, 1));
    names.push_back(id + ".json");
  }
  ASSERT_TRUE(h.wait_for_terminal(names, 90));
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const MeshCase& c = cases[i];
    const std::string id = "mesh-" + std::to_string(i);
    if (c.code.empty()) {
      expect_succeeded_with(h, id, c.reference);
      continue;
    }
    const json r = h.result(id + ".json");
    EXPECT_EQ(h.locations(id + ".json"), Strings{"failed"}) << c.file << ": " << r.dump();
    ASSERT_TRUE(r.is_object() && r["error"].is_object()) << c.file << ": " << r.dump();
    EXPECT_EQ(r["error"].value("code", ""), c.code) << c.file << ": " << r["error"].dump();
    EXPECT_NE(r["error"].value("message", "").find(c.file), std::string::npos)
        << c.file << ": the message must name the file: " << r["error"].dump();
    EXPECT_FALSE(r["error"].value("retryable", true)) << c.file;
    EXPECT_TRUE(r["outputs"].empty()) << c.file;
    EXPECT_FALSE(entry_exists(h.output_root() / id)) << c.file;
  }
}

TEST(MeshFaults, TruncatedNonFiniteAndOversizedMeshesFailAndGoodJobsAroundThemSucceed) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  ServiceHarness h("faults-meshes");
  h.generate_mesh("cube", "cube.ply");
  h.generate_mesh("sphere", "sphere.ply");  // ~25 KB
  h.generate_mesh("torus", "torus.ply");    // ~78 KB: over the limit below
  h.config()["max_input_bytes"] = 64 * kKiB;
  ASSERT_GT(fs::file_size(h.input_root() / "torus.ply"), 64 * kKiB);
  const std::string cube_ref = reference_samples(h, "cube.ply", 150, 1);
  const std::string sphere_ref = reference_samples(h, "sphere.ply", 150, 1);

  std::vector<MeshCase> cases = {{"cube.ply", "", cube_ref}, {"sphere.ply", "", sphere_ref}};
  // OFF, PLY and STL declare their counts (or an end marker), so every truncation is detectable
  // and must fail as bad_mesh. OBJ has no counts: a cut that ends on a record boundary is a
  // valid (smaller) mesh, so there the service must agree with `bluenoise sample`.
  fs::create_directories(h.input_root() / "trunc");
  for (const std::string source :
       {"part.off", "cube_with_fold.ply", "sphereWithHole.stl", "TinyTorus.obj"}) {
    const std::string bytes = read_file(shared_mesh_dir() / source);
    ASSERT_FALSE(bytes.empty()) << source;
    const fs::path p(source);
    for (const auto& [file, length] :
         truncations(p.stem().string(), p.extension().string(), bytes.size())) {
      const std::string relative = "trunc/" + file;
      write_bytes(h.input_root() / relative, bytes.substr(0, length));
      if (p.extension() != ".obj") {
        cases.push_back({relative, "bad_mesh", ""});
        continue;
      }
      const fs::path out = h.root() / (file + ".cli.ply");
      const CommandResult cli = run_bluenoise("sample " + quoted(h.input_root() / relative) +
                                              " -n 150 --seed 1 -o " + quoted(out));
      ASSERT_TRUE(cli.exit_code == 0 || cli.exit_code == 65) << relative << ": " << cli.stderr_text;
      cases.push_back({relative, cli.exit_code == 0 ? "" : "bad_mesh",
                       cli.exit_code == 0 ? read_file(out) : ""});
    }
  }
  // Non-finite coordinates, hand-written.
  fs::create_directories(h.input_root() / "nonfinite");
  const std::vector<std::pair<std::string, std::string>> nonfinite = {
      {"nonfinite/nan.off", tetrahedron_off("nan 0 0")},
      {"nonfinite/inf.off", tetrahedron_off("0 inf 0")},
      {"nonfinite/minus-inf.off", tetrahedron_off("0 0 -inf")},
      {"nonfinite/overflow.off", tetrahedron_off("0 0 1e999")},
      {"nonfinite/nan.obj", tetrahedron_obj("NaN 0 0")},
      {"nonfinite/inf.obj", tetrahedron_obj("0 Infinity 0")},
      {"nonfinite/nan.ply", tetrahedron_ply_with_nan()},
  };
  for (const auto& [file, text] : nonfinite) {
    write_bytes(h.input_root() / file, text);
    cases.push_back({file, "bad_mesh", ""});
  }
  const std::size_t oversize_index = cases.size();
  cases.push_back({"torus.ply", "bad_mesh", ""});  // over max_input_bytes
  cases.push_back({"cube.ply", "", cube_ref});     // and good ones after the bad ones
  cases.push_back({"sphere.ply", "", sphere_ref});

  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  run_mesh_cases(h, cases);
  const json oversize = h.result("mesh-" + std::to_string(oversize_index) + ".json");
  EXPECT_NE(oversize["error"].value("message", "").find("larger than 65536 bytes"),
            std::string::npos)
      << oversize.dump();
  std::size_t bad = 0;
  for (const MeshCase& c : cases) bad += c.code.empty() ? 0 : 1;
  EXPECT_GE(bad, 25u);
  std::printf("[ figures ] %zu mesh jobs, %zu bad, all settled\n", cases.size(), bad);
  EXPECT_TRUE(h.alive()) << "the service must survive every bad mesh";
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

// The mesh a job names is replaced between submissions (by rename, as producers publish): each
// job reads the file as it is when it runs, and one job's bad mesh does not touch the others.
// Replacing it *while* the service reads it cannot be made deterministic from outside (the
// read is one open + read loop of microseconds); the reader's size check (more bytes than fstat
// said -> error) is not observable without a hook.
TEST(MeshFaults, AMeshReplacedBetweenJobsIsReadAsItIsWhenEachJobRuns) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  ServiceHarness h("faults-mesh-swap");
  const std::string good = read_file(shared_mesh_dir() / "part.off");
  ASSERT_FALSE(good.empty());
  write_bytes(h.input_root() / "swap.off", good);
  const std::string reference = reference_samples(h, "swap.off", 200, 2);
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  const auto replace_with = [&](const std::string& bytes) {
    write_bytes(h.input_root() / ".swap.off.new", bytes);
    fs::rename(h.input_root() / ".swap.off.new", h.input_root() / "swap.off");
  };

  h.submit(make_job("swap-1", "swap.off", 200, 2));
  ASSERT_TRUE(h.wait_for_terminal({"swap-1.json"}, 30));
  replace_with(good.substr(0, good.size() / 2));
  h.submit(make_job("swap-2", "swap.off", 200, 2));
  ASSERT_TRUE(h.wait_for_terminal({"swap-2.json"}, 30));
  fs::remove(h.input_root() / "swap.off");
  h.submit(make_job("swap-3", "swap.off", 200, 2));
  ASSERT_TRUE(h.wait_for_terminal({"swap-3.json"}, 30));
  replace_with(good);
  h.submit(make_job("swap-4", "swap.off", 200, 2));
  ASSERT_TRUE(h.wait_for_terminal({"swap-4.json"}, 30));

  expect_succeeded_with(h, "swap-1", reference);
  expect_succeeded_with(h, "swap-4", reference);
  for (const auto& [name, code] : std::map<std::string, std::string>{
           {"swap-2.json", "bad_mesh"}, {"swap-3.json", "input_missing"}}) {
    EXPECT_EQ(h.locations(name), Strings{"failed"}) << name;
    const json r = h.result(name);
    EXPECT_EQ(r["error"].value("code", ""), code) << name << ": " << r.dump();
    EXPECT_NE(r["error"].value("message", "").find("swap.off"), std::string::npos) << r.dump();
  }
  EXPECT_TRUE(h.alive());
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

// A mesh rewritten in place (same bytes, so every copy that is read whole is the good mesh)
// while jobs read it: a read that overlaps a write is deferred as input_changed, and the job
// succeeds with the right samples once the writer stops. Never a torn mesh sampled.
TEST(MeshFaults, AMeshWrittenInPlaceWhileBeingReadIsDeferredAndRetriedNeverTorn) {
  ServiceHarness h("faults-mesh-busy");
  h.generate_mesh("cube", "cube.obj");
  // 24 MiB of comment after the cube, so one read of it spans several timestamp ticks.
  const std::string mesh =
      read_file(h.input_root() / "cube.obj") + "# " + std::string(24u << 20, 'x') + "\n";
  write_bytes(h.input_root() / "busy.obj", mesh);
  const std::string reference = reference_samples(h, "busy.obj", 200, 4);
  h.config()["backoff_initial_s"] = 0.2;
  h.config()["backoff_max_s"] = 0.2;
  h.start();
  ASSERT_TRUE(wait_until_serving(h));

  const int fd = ::open((h.input_root() / "busy.obj").c_str(), O_WRONLY | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    while (!stop.load()) {
      [[maybe_unused]] const ssize_t w = ::pwrite(fd, mesh.data(), 1, 0);  // the same byte
    }
  });
  h.submit(make_job("busy", "busy.obj", 200, 4));
  const bool deferred = poll_until([&] { return h.log_has("job_deferred", "busy.json"); }, 30.0);
  stop = true;
  writer.join();
  ::close(fd);
  ASSERT_TRUE(deferred) << "no read overlapped the writer in 30 s:\n" << h.log_tail();
  ASSERT_TRUE(h.wait_for_terminal({"busy.json"}, 60)) << h.spool_summary();
  bool input_changed = false;
  for (const json& e : events_of(h, "job_deferred", "busy.json"))
    if (e.value("code", "") == "input_changed" &&
        e.value("message", "").find("busy.obj") != std::string::npos)
      input_changed = true;
  EXPECT_TRUE(input_changed) << h.log_tail();
  expect_succeeded_with(h, "busy", reference);
  EXPECT_TRUE(h.alive());
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

// Finite coordinates so large that the bounding-box diagonal overflows (1e300) fail as
// bad_mesh naming the file, like NaN/Inf.
TEST(MeshFaults, HugeFiniteCoordinatesFailAsBadMeshNamingTheFile) {
  ServiceHarness h("faults-mesh-huge");
  write_bytes(h.input_root() / "huge.off", tetrahedron_off("1e300 0 0"));
  h.generate_mesh("cube", "cube.ply");
  const std::string reference = reference_samples(h, "cube.ply", 120, 3);
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  h.submit(make_job("huge", "huge.off", 150, 1));
  h.submit(make_job("after-huge", "cube.ply", 120, 3));
  ASSERT_TRUE(h.wait_for_terminal({"huge.json", "after-huge.json"}, 30));
  const json r = h.result("huge.json");
  EXPECT_EQ(h.locations("huge.json"), Strings{"failed"});
  EXPECT_EQ(r["error"].value("code", ""), "bad_mesh") << r.dump();
  EXPECT_NE(r["error"].value("message", "").find("huge.off"), std::string::npos) << r.dump();
  expect_succeeded_with(h, "after-huge", reference);
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

}  // namespace
}  // namespace bluenoise::testing
