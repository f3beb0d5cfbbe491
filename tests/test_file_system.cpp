// SPDX-License-Identifier: MIT
// The FileSystem contract (service/include/bluenoise/service/file_system.h), checked against
// both PosixFileSystem (in a fresh directory under /tmp) and the tests' MemoryFileSystem, plus
// the POSIX-only behaviour (symlinks, FIFOs, cross-process locks) and the memory-only helpers.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <future>
#include <string>
#include <thread>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/service/clock.h"
#include "bluenoise/service/file_system.h"
#include "memory_file_system.h"

namespace bluenoise::service {
namespace {

bool contains(const std::string& text, std::string_view part) {
  return text.find(part) != std::string::npos;
}

/// A PosixFileSystem rooted in a new directory under /tmp, removed afterwards.
class PosixEnv {
 public:
  PosixEnv() {
    std::string pattern = (std::filesystem::temp_directory_path() / "bluenoise-fs-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    root_ = pattern;
  }
  ~PosixEnv() {
    std::error_code ignored;
    std::filesystem::remove_all(root_, ignored);
  }
  PosixEnv(const PosixEnv&) = delete;
  PosixEnv& operator=(const PosixEnv&) = delete;
  FileSystem& fs() { return fs_; }
  [[nodiscard]] const std::string& root() const { return root_; }

 private:
  PosixFileSystem fs_;
  std::string root_;
};

/// A MemoryFileSystem with a manual clock, rooted in "/spool".
class MemoryEnv {
 public:
  MemoryEnv() { fs_.make_dirs(root_); }
  FileSystem& fs() { return fs_; }
  [[nodiscard]] const std::string& root() const { return root_; }

 private:
  ManualClock clock_;
  MemoryFileSystem fs_{clock_};
  std::string root_ = "/spool";
};

std::vector<std::string> names(const std::vector<DirEntry>& entries) {
  std::vector<std::string> out;
  for (const DirEntry& e : entries) out.push_back(e.name);
  return out;
}

/// Runs `f`, expects a bluenoise::Error and returns its code (Internal if none was thrown).
template <typename F>
ErrorCode error_code_of(F&& f, std::string* message = nullptr) {
  try {
    f();
  } catch (const Error& e) {
    if (message != nullptr) *message = e.what();
    return e.code();
  }
  ADD_FAILURE() << "no bluenoise::Error thrown";
  return ErrorCode::Internal;
}

template <typename Env>
class FileSystemContract : public ::testing::Test {
 protected:
  FileSystem& fs() { return env_.fs(); }
  std::string path(std::string_view name) const { return join(env_.root(), name); }
  const std::string& root() const { return env_.root(); }

 private:
  Env env_;
};

using Implementations = ::testing::Types<PosixEnv, MemoryEnv>;
class ImplementationNames {
 public:
  template <typename T>
  static std::string GetName(int) {
    return std::is_same_v<T, PosixEnv> ? "Posix" : "Memory";
  }
};
TYPED_TEST_SUITE(FileSystemContract, Implementations, ImplementationNames);

TYPED_TEST(FileSystemContract, WriteAtomicThenReadRoundTrips) {
  FileSystem& fs = this->fs();
  const std::string file = this->path("job.json");
  const std::string bytes("binary\0data\xff\n", 13);
  EXPECT_TRUE(fs.write_atomic(file, bytes, false));
  EXPECT_EQ(fs.kind(file), EntryKind::Regular);
  EXPECT_EQ(fs.read(file, 1000), bytes);
  // Replacing is allowed without no_replace.
  EXPECT_TRUE(fs.write_atomic(file, "second", false));
  EXPECT_EQ(fs.read(file, 1000), "second");
  EXPECT_TRUE(fs.write_atomic(this->path("empty"), "", false));
  EXPECT_EQ(fs.read(this->path("empty"), 0), "");
}

TYPED_TEST(FileSystemContract, NoReplaceReturnsFalseAndKeepsOldBytes) {
  FileSystem& fs = this->fs();
  const std::string file = this->path("result.json");
  EXPECT_TRUE(fs.write_atomic(file, "first", true));
  EXPECT_FALSE(fs.write_atomic(file, "second", true));
  EXPECT_EQ(fs.read(file, 100), "first");
}

TYPED_TEST(FileSystemContract, WriteAtomicLeavesNoTempFilesBehind) {
  FileSystem& fs = this->fs();
  ASSERT_TRUE(fs.write_atomic(this->path("a"), "1", false));
  ASSERT_TRUE(fs.write_atomic(this->path("a"), "2", false));
  ASSERT_TRUE(fs.write_atomic(this->path("b"), "3", true));
  ASSERT_FALSE(fs.write_atomic(this->path("b"), "4", true));
  EXPECT_THROW((void)fs.write_atomic(this->path("missing/c"), "5", false), Error);
  EXPECT_EQ(names(fs.list(this->root())), (std::vector<std::string>{"a", "b"}));
}

TYPED_TEST(FileSystemContract, WriteAtomicIntoMissingDirectoryCannotCreateOutput) {
  FileSystem& fs = this->fs();
  std::string message;
  EXPECT_EQ(
      error_code_of([&] { (void)fs.write_atomic(this->path("nope/x.ply"), "x", false); }, &message),
      ErrorCode::CannotCreateOutput);
  EXPECT_TRUE(contains(message, "nope")) << message;
  EXPECT_EQ(fs.kind(this->path("nope")), EntryKind::Missing);
}

TYPED_TEST(FileSystemContract, WriteAtomicOverDirectoryThrowsAndLeavesItAlone) {
  FileSystem& fs = this->fs();
  fs.make_dirs(this->path("d"));
  EXPECT_THROW((void)fs.write_atomic(this->path("d"), "x", false), Error);
  EXPECT_EQ(fs.kind(this->path("d")), EntryKind::Directory);
  EXPECT_EQ(names(fs.list(this->root())), (std::vector<std::string>{"d"}));
}

TYPED_TEST(FileSystemContract, RenameMovesFileAndKeepsMtime) {
  FileSystem& fs = this->fs();
  fs.make_dirs(this->path("claimed/i1"));
  ASSERT_TRUE(fs.write_atomic(this->path("j.json"), "job", false));
  fs.set_mtime(this->path("j.json"), 1'500'000'000.5);
  EXPECT_TRUE(fs.rename(this->path("j.json"), this->path("claimed/i1/j.json"), false));
  EXPECT_EQ(fs.kind(this->path("j.json")), EntryKind::Missing);
  EXPECT_EQ(fs.read(this->path("claimed/i1/j.json"), 100), "job");
  EXPECT_NEAR(fs.mtime(this->path("claimed/i1/j.json")), 1'500'000'000.5, 1e-6);
}

TYPED_TEST(FileSystemContract, RenameOfMissingSourceReturnsFalse) {
  FileSystem& fs = this->fs();
  EXPECT_FALSE(fs.rename(this->path("gone"), this->path("there"), false));
  EXPECT_FALSE(fs.rename(this->path("gone"), this->path("there"), true));
  EXPECT_EQ(fs.kind(this->path("there")), EntryKind::Missing);
}

TYPED_TEST(FileSystemContract, RenameNoReplaceOntoExistingReturnsFalseAndTouchesNothing) {
  FileSystem& fs = this->fs();
  ASSERT_TRUE(fs.write_atomic(this->path("from"), "new", false));
  ASSERT_TRUE(fs.write_atomic(this->path("to"), "old", false));
  EXPECT_FALSE(fs.rename(this->path("from"), this->path("to"), true));
  EXPECT_EQ(fs.read(this->path("from"), 100), "new");
  EXPECT_EQ(fs.read(this->path("to"), 100), "old");
  // Without no_replace it replaces.
  EXPECT_TRUE(fs.rename(this->path("from"), this->path("to"), false));
  EXPECT_EQ(fs.read(this->path("to"), 100), "new");
  EXPECT_EQ(fs.kind(this->path("from")), EntryKind::Missing);
}

TYPED_TEST(FileSystemContract, RenameIntoMissingDirectoryThrows) {
  FileSystem& fs = this->fs();
  ASSERT_TRUE(fs.write_atomic(this->path("f"), "x", false));
  EXPECT_THROW((void)fs.rename(this->path("f"), this->path("no/such/f"), false), Error);
  EXPECT_EQ(fs.read(this->path("f"), 100), "x");
}

TYPED_TEST(FileSystemContract, RenameMovesDirectoriesWithContents) {
  FileSystem& fs = this->fs();
  fs.make_dirs(this->path("work/j/attempt-1"));
  ASSERT_TRUE(fs.write_atomic(this->path("work/j/attempt-1/out"), "o", false));
  EXPECT_TRUE(fs.rename(this->path("work/j"), this->path("work/k"), true));
  EXPECT_EQ(fs.kind(this->path("work/j")), EntryKind::Missing);
  EXPECT_EQ(fs.read(this->path("work/k/attempt-1/out"), 10), "o");
}

TYPED_TEST(FileSystemContract, ConcurrentRenamesOfOneSourceHaveExactlyOneWinner) {
  FileSystem& fs = this->fs();
  constexpr int kThreads = 4;
  for (int round = 0; round < 20; ++round) {
    const std::string job = this->path("inbox-" + std::to_string(round));
    ASSERT_TRUE(fs.write_atomic(job, "j", false));
    for (int t = 0; t < kThreads; ++t) fs.make_dirs(this->path("claimed-" + std::to_string(t)));
    std::vector<std::string> targets;
    for (int t = 0; t < kThreads; ++t) {
      std::string name = "j";
      name += std::to_string(round);
      targets.push_back(join(this->path("claimed-" + std::to_string(t)), name));
    }
    std::atomic<int> winners{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < kThreads; ++t) {
      threads.emplace_back([&, t] {
        if (fs.rename(job, targets[t], false)) ++winners;
      });
    }
    for (std::thread& th : threads) th.join();
    EXPECT_EQ(winners.load(), 1) << "round " << round;
  }
}

TYPED_TEST(FileSystemContract, ConcurrentNoReplaceWritesCommitOnce) {
  FileSystem& fs = this->fs();
  constexpr int kThreads = 4;
  const std::string result = this->path("result.json");
  std::atomic<int> winners{0};
  std::atomic<int> winner_id{-1};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      if (fs.write_atomic(result, "writer " + std::to_string(t), true)) {
        ++winners;
        winner_id = t;
      }
    });
  }
  for (std::thread& th : threads) th.join();
  ASSERT_EQ(winners.load(), 1);
  EXPECT_EQ(fs.read(result, 100), "writer " + std::to_string(winner_id.load()));
  EXPECT_EQ(names(fs.list(this->root())), (std::vector<std::string>{"result.json"}));
}

TYPED_TEST(FileSystemContract, ListIsSortedWithKindsAndMissingIsEmpty) {
  FileSystem& fs = this->fs();
  ASSERT_TRUE(fs.write_atomic(this->path("b"), "", false));
  ASSERT_TRUE(fs.write_atomic(this->path("a"), "", false));
  ASSERT_TRUE(fs.write_atomic(this->path("B"), "", false));
  fs.make_dirs(this->path("c"));
  ASSERT_TRUE(fs.write_atomic(this->path("c/inner"), "", false));  // not listed at top level
  const std::vector<DirEntry> entries = fs.list(this->root());
  EXPECT_EQ(names(entries), (std::vector<std::string>{"B", "a", "b", "c"}));
  ASSERT_EQ(entries.size(), 4U);
  EXPECT_EQ(entries[0].kind, EntryKind::Regular);
  EXPECT_EQ(entries[3].kind, EntryKind::Directory);
  EXPECT_TRUE(fs.list(this->path("does-not-exist")).empty());
  EXPECT_EQ(fs.kind(this->path("does-not-exist")), EntryKind::Missing);
  EXPECT_EQ(fs.kind(this->path("b/under-a-file")), EntryKind::Missing);
  EXPECT_THROW((void)fs.list(this->path("b")), Error);  // a file is not a directory
}

TYPED_TEST(FileSystemContract, RemoveFilesAndEmptyDirectories) {
  FileSystem& fs = this->fs();
  ASSERT_TRUE(fs.write_atomic(this->path("f"), "x", false));
  fs.make_dirs(this->path("empty"));
  fs.make_dirs(this->path("full"));
  ASSERT_TRUE(fs.write_atomic(this->path("full/x"), "x", false));
  fs.remove(this->path("f"));
  fs.remove(this->path("empty"));
  fs.remove(this->path("never-existed"));
  EXPECT_THROW(fs.remove(this->path("full")), Error);
  EXPECT_EQ(names(fs.list(this->root())), (std::vector<std::string>{"full"}));
}

TYPED_TEST(FileSystemContract, RemoveTreeRemovesEverythingBelow) {
  FileSystem& fs = this->fs();
  fs.make_dirs(this->path("work/j/attempt-1/deep"));
  ASSERT_TRUE(fs.write_atomic(this->path("work/j/attempt-1/deep/f"), "x", false));
  ASSERT_TRUE(fs.write_atomic(this->path("work/j/g"), "y", false));
  ASSERT_TRUE(fs.write_atomic(this->path("work/keep"), "z", false));
  fs.remove_tree(this->path("work/j"));
  EXPECT_EQ(fs.kind(this->path("work/j")), EntryKind::Missing);
  EXPECT_EQ(names(fs.list(this->path("work"))), (std::vector<std::string>{"keep"}));
  fs.remove_tree(this->path("work/j"));     // missing is fine
  fs.remove_tree(this->path("work/keep"));  // a plain file too
  EXPECT_TRUE(fs.list(this->path("work")).empty());
}

TYPED_TEST(FileSystemContract, SetMtimeRoundTripsWithSubSecondPrecision) {
  FileSystem& fs = this->fs();
  const std::string file = this->path("deferred-job");
  ASSERT_TRUE(fs.write_atomic(file, "x", false));
  fs.set_mtime(file, 1'700'000'123.25);
  EXPECT_NEAR(fs.mtime(file), 1'700'000'123.25, 1e-6);
  fs.set_mtime(file, 2'000'000'000.000001);
  EXPECT_NEAR(fs.mtime(file), 2'000'000'000.000001, 1e-6);
  fs.make_dirs(this->path("d"));
  fs.set_mtime(this->path("d"), 12345.5);
  EXPECT_NEAR(fs.mtime(this->path("d")), 12345.5, 1e-6);
  EXPECT_EQ(error_code_of([&] { (void)fs.mtime(this->path("missing")); }), ErrorCode::InputMissing);
  EXPECT_EQ(error_code_of([&] { fs.set_mtime(this->path("missing"), 1.0); }),
            ErrorCode::InputMissing);
}

TYPED_TEST(FileSystemContract, TryLockIsExclusiveUntilReleased) {
  FileSystem& fs = this->fs();
  fs.make_dirs(this->path("instances"));
  const std::string lock_path = this->path("instances/a.lock");
  std::unique_ptr<FileLock> first = fs.try_lock(lock_path);
  ASSERT_NE(first, nullptr);
  EXPECT_EQ(fs.kind(lock_path), EntryKind::Regular);  // created
  EXPECT_EQ(fs.try_lock(lock_path), nullptr);         // same process, second object: conflict
  std::unique_ptr<FileLock> other = fs.try_lock(this->path("instances/b.lock"));
  EXPECT_NE(other, nullptr);  // a different file is independent
  first.reset();
  std::unique_ptr<FileLock> again = fs.try_lock(lock_path);
  EXPECT_NE(again, nullptr);
  EXPECT_THROW((void)fs.try_lock(this->path("no-dir/x.lock")), Error);
}

TYPED_TEST(FileSystemContract, ReadEnforcesSizeLimitAndKinds) {
  FileSystem& fs = this->fs();
  const std::string file = this->path("ten");
  ASSERT_TRUE(fs.write_atomic(file, "0123456789", false));
  EXPECT_EQ(fs.read(file, 10), "0123456789");
  std::string message;
  EXPECT_EQ(error_code_of([&] { (void)fs.read(file, 9); }, &message), ErrorCode::InvalidInput);
  EXPECT_TRUE(contains(message, "larger than 9 bytes")) << message;
  EXPECT_TRUE(contains(message, file)) << message;
  EXPECT_EQ(error_code_of([&] { (void)fs.read(this->path("missing"), 10); }),
            ErrorCode::InputMissing);
  fs.make_dirs(this->path("dir"));
  EXPECT_EQ(error_code_of([&] { (void)fs.read(this->path("dir"), 10); }), ErrorCode::InvalidInput);
}

TYPED_TEST(FileSystemContract, MakeDirsIsMkdirP) {
  FileSystem& fs = this->fs();
  fs.make_dirs(this->path("a/b/c"));
  EXPECT_EQ(fs.kind(this->path("a/b/c")), EntryKind::Directory);
  fs.make_dirs(this->path("a/b/c"));  // existing is fine
  fs.make_dirs(this->path("a//b/c/"));
  EXPECT_EQ(names(fs.list(this->path("a/b"))), (std::vector<std::string>{"c"}));
}

TYPED_TEST(FileSystemContract, MakeDirsThroughRegularFileThrows) {
  FileSystem& fs = this->fs();
  ASSERT_TRUE(fs.write_atomic(this->path("file"), "x", false));
  std::string message;
  EXPECT_EQ(error_code_of([&] { fs.make_dirs(this->path("file/sub")); }, &message), ErrorCode::Io);
  EXPECT_TRUE(contains(message, "not a directory")) << message;
  EXPECT_THROW(fs.make_dirs(this->path("file")), Error);
  EXPECT_EQ(fs.read(this->path("file"), 10), "x");
}

TYPED_TEST(FileSystemContract, FreeBytesIsPositive) {
  EXPECT_GT(this->fs().free_bytes(this->root()), 0U);
}

// --- join / parent_dir ----------------------------------------------------------------------

TEST(PathHelpers, JoinAndParentDir) {
  EXPECT_EQ(join("a/b", "c"), "a/b/c");
  EXPECT_EQ(join("a/b/", "c"), "a/b/c");
  EXPECT_EQ(join("", "c"), "c");
  EXPECT_EQ(join("/", "c"), "/c");
  EXPECT_EQ(parent_dir("a/b/c"), "a/b");
  EXPECT_EQ(parent_dir("c"), ".");
  EXPECT_EQ(parent_dir("/c"), "/");
  EXPECT_EQ(parent_dir("/"), "/");
  EXPECT_EQ(parent_dir("a/b/"), "a");
}

TEST(SystemClockTest, NowIsWallClockSeconds) {
  const SystemClock clock;
  const double t = clock.now();
  EXPECT_GT(t, 1.6e9);  // after 2020
  EXPECT_LT(t, 4.1e9);
  const auto expected =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  EXPECT_NEAR(t, expected, 5.0);
}

// --- POSIX only ---------------------------------------------------------------------------

class PosixOnly : public ::testing::Test {
 protected:
  std::string path(std::string_view name) const { return join(env_.root(), name); }
  FileSystem& fs() { return env_.fs(); }

 private:
  PosixEnv env_;
};

TEST_F(PosixOnly, SymlinkIsListedAsSymlinkAndNeverRead) {
  ASSERT_TRUE(fs().write_atomic(path("secret"), "TOP-SECRET", false));
  ASSERT_EQ(::symlink(path("secret").c_str(), path("link").c_str()), 0);
  const std::vector<DirEntry> entries = fs().list(path(""));
  ASSERT_EQ(names(entries), (std::vector<std::string>{"link", "secret"}));
  EXPECT_EQ(entries[0].kind, EntryKind::Symlink);
  EXPECT_EQ(fs().kind(path("link")), EntryKind::Symlink);
  std::string message;
  EXPECT_EQ(error_code_of([&] { (void)fs().read(path("link"), 100); }, &message),
            ErrorCode::InvalidInput);
  EXPECT_TRUE(contains(message, "symbolic link")) << message;
  EXPECT_FALSE(contains(message, "TOP-SECRET")) << message;
  // A dangling symlink is still a Symlink, not Missing.
  ASSERT_EQ(::symlink("/nonexistent/target", path("dangling").c_str()), 0);
  EXPECT_EQ(fs().kind(path("dangling")), EntryKind::Symlink);
}

TEST_F(PosixOnly, SetMtimeOnSymlinkDoesNotTouchTarget) {
  ASSERT_TRUE(fs().write_atomic(path("target"), "x", false));
  fs().set_mtime(path("target"), 1'000'000'000.0);
  ASSERT_EQ(::symlink("target", path("link").c_str()), 0);
  fs().set_mtime(path("link"), 1'600'000'000.0);
  EXPECT_NEAR(fs().mtime(path("link")), 1'600'000'000.0, 1e-6);
  EXPECT_NEAR(fs().mtime(path("target")), 1'000'000'000.0, 1e-6);
}

TEST_F(PosixOnly, ReadOfFifoThrowsInsteadOfBlocking) {
  const std::string fifo = path("fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  EXPECT_EQ(fs().list(path(""))[0].kind, EntryKind::Other);
  auto result = std::async(std::launch::async,
                           [&] { return error_code_of([&] { (void)fs().read(fifo, 100); }); });
  if (result.wait_for(std::chrono::seconds(5)) == std::future_status::timeout) {
    // Unblock the reader so the test fails instead of hanging.
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    ADD_FAILURE() << "read() of a FIFO blocked";
    result.wait();
    if (fd >= 0) ::close(fd);
    return;
  }
  EXPECT_EQ(result.get(), ErrorCode::InvalidInput);
}

TEST_F(PosixOnly, ReadOfDeviceThrows) {
  EXPECT_EQ(error_code_of([&] { (void)fs().read("/dev/zero", 100); }), ErrorCode::InvalidInput);
}

TEST_F(PosixOnly, MakeDirsFollowsLinksToDirectoriesLikeMkdirP) {
  ASSERT_TRUE(std::filesystem::create_directory(path("real")));
  ASSERT_EQ(::symlink(path("real").c_str(), path("inbox").c_str()), 0);
  fs().make_dirs(path("inbox/sub"));
  EXPECT_TRUE(std::filesystem::is_directory(path("real/sub")));
  // A link to a regular file is not a directory.
  fs().write_atomic(path("file"), "x", false);
  ASSERT_EQ(::symlink(path("file").c_str(), path("to-file").c_str()), 0);
  EXPECT_EQ(error_code_of([&] { fs().make_dirs(path("to-file/sub")); }), ErrorCode::Io);
}

TEST_F(PosixOnly, RemoveTreeUnlinksSymlinksWithoutFollowing) {
  ASSERT_TRUE(std::filesystem::create_directories(path("outside/data")));
  ASSERT_TRUE(fs().write_atomic(path("outside/data/keep"), "k", false));
  fs().make_dirs(path("tree/sub"));
  ASSERT_EQ(::symlink(path("outside").c_str(), path("tree/sub/link-to-dir").c_str()), 0);
  ASSERT_EQ(::symlink(path("outside/data/keep").c_str(), path("tree/link-to-file").c_str()), 0);
  fs().remove_tree(path("tree"));
  EXPECT_EQ(fs().kind(path("tree")), EntryKind::Missing);
  EXPECT_EQ(fs().read(path("outside/data/keep"), 10), "k");
  // A symlink given directly is removed itself.
  ASSERT_EQ(::symlink(path("outside").c_str(), path("top-link").c_str()), 0);
  fs().remove_tree(path("top-link"));
  EXPECT_EQ(fs().kind(path("top-link")), EntryKind::Missing);
  EXPECT_EQ(fs().kind(path("outside/data/keep")), EntryKind::Regular);
}

TEST_F(PosixOnly, WriteAtomicCreatesMode0644AndNoTempOnFailure) {
  ASSERT_TRUE(fs().write_atomic(path("out.ply"), "ply", false));
  struct stat st {};
  ASSERT_EQ(::lstat(path("out.ply").c_str(), &st), 0);
  const mode_t mask = ::umask(0);
  ::umask(mask);
  EXPECT_EQ(st.st_mode & 0777, 0644 & ~mask);
  // A rename that fails (the destination is a non-empty directory) removes the temp file.
  fs().make_dirs(path("busy"));
  ASSERT_TRUE(fs().write_atomic(path("busy/x"), "x", false));
  EXPECT_THROW((void)fs().write_atomic(path("busy"), "y", false), Error);
  EXPECT_EQ(names(fs().list(path(""))), (std::vector<std::string>{"busy", "out.ply"}));
}

TEST_F(PosixOnly, LockConflictsAcrossProcessesToo) {
  const std::string lock_path = path("instance.lock");
  std::unique_ptr<FileLock> held = fs().try_lock(lock_path);
  ASSERT_NE(held, nullptr);
  const auto child_can_lock = [&] {
    const pid_t pid = ::fork();
    if (pid == 0) {
      PosixFileSystem child_fs;
      std::unique_ptr<FileLock> mine = child_fs.try_lock(lock_path);
      ::_exit(mine == nullptr ? 3 : 0);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  EXPECT_EQ(child_can_lock(), 3);  // held by us
  held.reset();
  EXPECT_EQ(child_can_lock(), 0);  // released
}

/// In a forked child: new user + mount namespace, a 64 KiB tmpfs on `dir`, then a write that
/// cannot fit. Exit codes: 0 ok, 77 no namespaces here (skip), others = which check failed.
int disk_full_child(const std::string& dir) {
  const uid_t uid = ::getuid();
  const gid_t gid = ::getgid();
  if (::unshare(CLONE_NEWUSER | CLONE_NEWNS) != 0) return 77;
  const auto write_file = [](const char* file, const std::string& text) {
    const int fd = ::open(file, O_WRONLY | O_CLOEXEC);
    if (fd < 0) return false;
    const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
    ::close(fd);
    return ok;
  };
  write_file("/proc/self/setgroups", "deny");
  if (!write_file("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1") ||
      !write_file("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1")) {
    return 77;
  }
  ::mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr);
  if (::mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=64k") != 0) return 77;
  PosixFileSystem fs;
  if (!fs.write_atomic(join(dir, "small"), "fits", false)) return 2;
  for (const bool no_replace : {false, true}) {
    try {
      (void)fs.write_atomic(join(dir, "big"), std::string(256 * 1024, 'x'), no_replace);
      return 3;  // should not fit
    } catch (const Error& e) {
      if (e.code() != ErrorCode::Temporary) return 4;
      if (!contains(e.what(), "disk full") || !contains(e.what(), "big")) return 5;
    }
    const std::vector<DirEntry> left = fs.list(dir);
    if (left.size() != 1 || left[0].name != "small") return 6;  // temp file removed
  }
  if (fs.read(join(dir, "small"), 100) != "fits") return 7;
  return 0;
}

TEST_F(PosixOnly, DiskFullIsTemporaryAndLeavesNoTempFile) {
  const std::string dir = path("tiny");
  fs().make_dirs(dir);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) ::_exit(disk_full_child(dir));
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 77) {
    GTEST_SKIP() << "cannot mount a tmpfs in a user namespace here; the memory file system's "
                    "fault injection covers disk full";
  }
  EXPECT_EQ(WEXITSTATUS(status), 0) << "failed check number " << WEXITSTATUS(status);
}

// A file written in place while it is read gives a torn copy; read() must notice (size or
// times changed) and say Temporary, naming the file, rather than return it.
TEST_F(PosixOnly, ReadOfAFileWrittenInPlaceMeanwhileThrowsTemporary) {
  const std::string file = path("busy.off");
  const std::string content(32u << 20, 'x');
  ASSERT_TRUE(fs().write_atomic(file, content, false));
  const int fd = ::open(file.c_str(), O_WRONLY | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  std::atomic<bool> stop{false};
  std::atomic<long> writes{0};
  // Rewrites the same byte (so the content stays what it was) as fast as it can.
  std::thread writer([&] {
    while (!stop.load()) {
      if (::pwrite(fd, "x", 1, 0) == 1) writes.fetch_add(1);
    }
  });
  while (writes.load() == 0) std::this_thread::yield();
  int torn = 0;
  std::string message;
  for (int i = 0; i < 20 && torn == 0; ++i) {
    try {
      const std::string copy = fs().read(file, SIZE_MAX);
      EXPECT_EQ(copy.size(), content.size());
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::Temporary) << e.what();
      message = e.what();
      ++torn;
    }
  }
  stop = true;
  writer.join();
  ::close(fd);
  EXPECT_EQ(torn, 1) << "20 reads of 32 MiB during " << writes.load()
                     << " in-place writes were all taken as stable";
  EXPECT_NE(message.find("busy.off"), std::string::npos) << message;
  EXPECT_NE(message.find("changed while it was being read"), std::string::npos) << message;
  EXPECT_EQ(fs().read(file, SIZE_MAX), content) << "once the writer stops, the file reads whole";
}

TEST_F(PosixOnly, FreeBytesMatchesStatvfsAndMissingDirThrows) {
  EXPECT_GT(fs().free_bytes(path("")), 0U);
  EXPECT_THROW((void)fs().free_bytes(path("missing")), Error);
}

// --- Memory only --------------------------------------------------------------------------

class MemoryOnly : public ::testing::Test {
 protected:
  ManualClock clock_{1000.0};
  MemoryFileSystem fs_{clock_};
};

TEST_F(MemoryOnly, SymlinksAndSpecialsAreListedAndNotReadable) {
  fs_.make_dirs("inbox");
  ASSERT_TRUE(fs_.write_atomic("inbox/job.json", "{}", false));
  fs_.add_symlink("inbox/link.json", "/etc/passwd");
  fs_.add_special("inbox/fifo.json");
  const std::vector<DirEntry> entries = fs_.list("inbox");
  ASSERT_EQ(names(entries), (std::vector<std::string>{"fifo.json", "job.json", "link.json"}));
  EXPECT_EQ(entries[0].kind, EntryKind::Other);
  EXPECT_EQ(entries[1].kind, EntryKind::Regular);
  EXPECT_EQ(entries[2].kind, EntryKind::Symlink);
  EXPECT_EQ(error_code_of([&] { (void)fs_.read("inbox/link.json", 100); }),
            ErrorCode::InvalidInput);
  EXPECT_EQ(error_code_of([&] { (void)fs_.read("inbox/fifo.json", 100); }),
            ErrorCode::InvalidInput);
  EXPECT_THROW(fs_.make_dirs("inbox/link.json/x"), Error);
}

TEST_F(MemoryOnly, WritesAreStampedByTheClockAndRenameKeepsMtime) {
  fs_.make_dirs("a");
  ASSERT_TRUE(fs_.write_atomic("a/f", "x", false));
  EXPECT_EQ(fs_.mtime("a/f"), 1000.0);
  clock_.advance(50.0);
  ASSERT_TRUE(fs_.rename("a/f", "g", false));
  EXPECT_EQ(fs_.mtime("g"), 1000.0);
  ASSERT_TRUE(fs_.write_atomic("g", "y", false));
  EXPECT_EQ(fs_.mtime("g"), 1050.0);
}

TEST_F(MemoryOnly, InjectedWriteFaultsThrowTheGivenCodeAndChangeNothing) {
  fs_.make_dirs("out");
  fs_.make_dirs("done");
  ASSERT_TRUE(fs_.write_atomic("out/a", "old", false));
  fs_.fail_writes_with(ErrorCode::Temporary, "out/");
  std::string message;
  EXPECT_EQ(error_code_of([&] { (void)fs_.write_atomic("out/a", "new", false); }, &message),
            ErrorCode::Temporary);
  EXPECT_TRUE(contains(message, "disk full")) << message;
  EXPECT_EQ(fs_.contents("out/a"), "old");
  EXPECT_TRUE(fs_.write_atomic("done/b", "ok", false));  // other prefixes unaffected
  fs_.fail_writes_with(ErrorCode::Io, "done/");
  EXPECT_EQ(error_code_of([&] { (void)fs_.write_atomic("done/c", "x", true); }), ErrorCode::Io);
  EXPECT_TRUE(fs_.write_atomic("out/a", "new", false));  // the earlier prefix is replaced
  fs_.fail_writes_with(ErrorCode::Io, "");
  EXPECT_TRUE(fs_.write_atomic("done/c", "x", true));
  EXPECT_EQ(fs_.files_under("."), (std::vector<std::string>{"done/b", "done/c", "out/a"}));
}

TEST_F(MemoryOnly, FreeBytesIsConfigurable) {
  EXPECT_GT(fs_.free_bytes("."), std::uint64_t{1} << 30);
  fs_.set_free_bytes(12345);
  EXPECT_EQ(fs_.free_bytes("."), 12345U);
}

TEST_F(MemoryOnly, HelpersAndOperationCount) {
  fs_.make_dirs("/spool/work/j");
  const std::uint64_t before = fs_.operation_count();
  ASSERT_TRUE(fs_.write_atomic("/spool/work/j/x", "1", false));
  ASSERT_TRUE(fs_.write_atomic("/spool/top", "2", false));
  (void)fs_.list("/spool");
  EXPECT_EQ(fs_.operation_count(), before + 3);
  EXPECT_EQ(fs_.files_under("/spool"), (std::vector<std::string>{"top", "work/j/x"}));
  EXPECT_EQ(fs_.files_under("/spool/work"), (std::vector<std::string>{"j/x"}));
  EXPECT_TRUE(fs_.files_under("/nowhere").empty());
  EXPECT_EQ(fs_.contents("/spool/./work//j/x"), "1");
  EXPECT_EQ(error_code_of([&] { (void)fs_.contents("/spool/missing"); }), ErrorCode::InputMissing);
}

TEST_F(MemoryOnly, LockOutlivingTheFileSystemIsSafe) {
  std::unique_ptr<FileLock> lock;
  {
    MemoryFileSystem other(clock_);
    lock = other.try_lock("x.lock");
    ASSERT_NE(lock, nullptr);
    EXPECT_EQ(other.try_lock("x.lock"), nullptr);
  }
  lock.reset();  // must not touch the destroyed file system
  SUCCEED();
}

}  // namespace
}  // namespace bluenoise::service

// ---- Jobs against a folder swapped for a symlink (input and output side) --------------------

#include <sys/syscall.h>

#include "bluenoise/service/job_runner.h"
#include "bluenoise/service/sha256.h"

namespace bluenoise::service {
namespace {

#ifndef RENAME_EXCHANGE
#define RENAME_EXCHANGE (1 << 1)
#endif

constexpr const char* kCubeOff =
    "OFF\n8 12 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
    "3 0 2 1\n3 0 3 2\n3 4 5 6\n3 4 6 7\n3 0 1 5\n3 0 5 4\n3 1 2 6\n3 1 6 5\n"
    "3 2 3 7\n3 2 7 6\n3 3 0 4\n3 3 4 7\n";
constexpr const char* kTetraOff =  // the file outside: 4 triangles, told apart from the cube's 12
    "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr) << path;
  std::fwrite(text.data(), 1, text.size(), f);
  std::fclose(f);
}

/// Swaps `dir` and `link` (a symlink to a folder outside) with renameat2(RENAME_EXCHANGE) in a
/// loop until stopped; leaves `dir` the real folder.
class FolderSwapper {
 public:
  FolderSwapper(std::filesystem::path dir, std::filesystem::path link)
      : dir_(std::move(dir)), link_(std::move(link)), thread_([this] { loop(); }) {}
  ~FolderSwapper() { stop(); }
  FolderSwapper(const FolderSwapper&) = delete;
  FolderSwapper& operator=(const FolderSwapper&) = delete;
  void stop() {
    if (!thread_.joinable()) return;
    stop_ = true;
    thread_.join();
    if (std::filesystem::is_symlink(dir_)) exchange();
  }
  [[nodiscard]] long swaps() const { return swaps_; }

 private:
  bool exchange() {
    return ::syscall(SYS_renameat2, AT_FDCWD, dir_.c_str(), AT_FDCWD, link_.c_str(),
                     RENAME_EXCHANGE) == 0;
  }
  void loop() {
    while (!stop_)
      if (exchange()) ++swaps_;
  }
  std::filesystem::path dir_, link_;
  std::atomic<bool> stop_{false};
  std::atomic<long> swaps_{0};
  std::thread thread_;
};

std::vector<std::string> temp_files_under(const std::filesystem::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp-") != std::string::npos)
      out.push_back(e.path().string());
  return out;
}

TEST(PosixConfinement, SymlinkSwapRaceNeverEscapesEitherRoot) {
  PosixEnv env;
  const std::filesystem::path root(env.root());
  const std::filesystem::path in = root / "in", out = root / "out", outside = root / "outside";
  write_file(in / "racedir" / "cube.off", kCubeOff);
  write_file(outside / "cube.off", kTetraOff);
  std::filesystem::create_directories(out / "racedir");
  std::filesystem::create_directory_symlink(outside, in / "swap");
  std::filesystem::create_directory_symlink(outside, out / "swap");
  write_file(root / "jobs" / "keep", "");

  ServiceConfig config;
  config.input_root = in.string();
  config.output_root = out.string();
  config.min_free_bytes = 0;
  const WorkerInfo worker = this_worker("race");
  PosixFileSystem fs;
  const SystemClock clock;
  const JobContext context{.fs = fs,
                           .config = config,
                           .worker = worker,
                           .clock = clock,
                           .cancel = {},
                           .spool_root = {},
                           .on_stage = {}};
  constexpr int kJobs = 500;
  const auto run_side = [&](bool output_side, const std::filesystem::path& swapped,
                            const std::filesystem::path& link) {
    int succeeded = 0, escapes = 0;
    std::vector<nlohmann::json> results;
    FolderSwapper swapper(swapped, link);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    for (int i = 0; i < kJobs && std::chrono::steady_clock::now() < deadline; ++i) {
      const std::string id = std::string(output_side ? "o" : "i") + std::to_string(i);
      const std::string job = R"({"schema_version": 1, "job_id": ")" + id +
                              R"(", "input": {"mesh": ")" +
                              (output_side ? "cube.off" : "racedir/cube.off") +
                              R"("}, "sampling": {"target_samples": 20, "subdivision": 0},
                                 "outputs": {"samples": "racedir/)" +
                              id + R"(.ply"}})";
      const std::filesystem::path job_path = root / "jobs" / (id + ".json");
      write_file(job_path, job);
      const JobRun run = run_job(context, job_path.string(), id + ".json", 1, {});
      if (run.disposition != Disposition::Done) continue;
      ++succeeded;
      if (run.result["report"]["input"]["triangles"] != 12) ++escapes;  // read the tetrahedron
      results.push_back(run.result);
    }
    swapper.stop();
    EXPECT_GT(swapper.swaps(), 100) << "the swapper barely ran";
    EXPECT_EQ(escapes, 0) << (output_side ? "output" : "input") << " side";
    EXPECT_GT(succeeded, 0);
    // Every committed output is where its result says, with its checksum.
    for (const nlohmann::json& r : results) {
      const std::string rel = r["outputs"][0]["path"];
      std::string bytes;
      EXPECT_NO_THROW(bytes = fs.read((out / rel).string(), 1 << 20)) << rel;
      EXPECT_EQ(sha256_hex(bytes), r["outputs"][0]["sha256"]) << rel;
    }
  };
  // Input side: in/racedir swapped with in/swap -> outside.
  std::filesystem::create_directories(in / "racedir");
  write_file(in / "cube.off", kCubeOff);
  run_side(false, in / "racedir", in / "swap");
  // Output side: out/racedir swapped with out/swap -> outside.
  run_side(true, out / "racedir", out / "swap");
  std::vector<std::string> outside_files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(outside))
    if (e.path().filename() != "cube.off") outside_files.push_back(e.path().string());
  EXPECT_EQ(outside_files, std::vector<std::string>{}) << "files written outside the roots";
  EXPECT_EQ(temp_files_under(out), std::vector<std::string>{});
  EXPECT_EQ(temp_files_under(outside), std::vector<std::string>{});
}

TEST(PosixConfinement, WriteBeneathRefusesALinkedFolderAndReadBeneathNamesIt) {
  PosixEnv env;
  const std::filesystem::path root(env.root());
  std::filesystem::create_directories(root / "real");
  std::filesystem::create_directories(root / "r");
  std::filesystem::create_directory_symlink(root / "real", root / "r" / "link");
  PosixFileSystem fs;
  try {
    fs.write_beneath((root / "r").string(), "link/x.ply", "data");
    ADD_FAILURE() << "wrote through a link";
  } catch (const BeneathError& e) {
    EXPECT_EQ(e.problem(), BeneathProblem::Symlink);
    EXPECT_EQ(e.component(), "link");
  }
  EXPECT_FALSE(std::filesystem::exists(root / "real" / "x.ply"));
  fs.write_beneath((root / "r").string(), "new/deeper/x.ply", "data");
  EXPECT_EQ(fs.read((root / "r" / "new" / "deeper" / "x.ply").string(), 10), "data");
  FileIdentity id;
  EXPECT_EQ(fs.read_beneath((root / "r").string(), "new/deeper/x.ply", 10, &id), "data");
  EXPECT_EQ(fs.identity_beneath((root / "r").string(), "new/deeper/x.ply"), id);
  EXPECT_EQ(fs.identity_beneath((root / "r").string(), "new/none.ply"), std::nullopt);
}

TEST(PosixConfinement, TempFileNameStaysUnderNameMaxFor255ByteNames) {
  PosixEnv env;
  PosixFileSystem fs;
  const std::string name(255, 'n');
  EXPECT_TRUE(fs.write_atomic(env.root() + "/" + name, "x", true));
  EXPECT_EQ(fs.read(env.root() + "/" + name, 10), "x");
}

}  // namespace
}  // namespace bluenoise::service
