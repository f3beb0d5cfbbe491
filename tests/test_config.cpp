// SPDX-License-Identifier: MIT
// Service configuration (service/src/config.cpp), config/service.json and
// config/config.schema.json.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/service/config.h"
#include "bluenoise/service/failure.h"
#include "cli_runner.h"
#include "test_support.h"

namespace bluenoise::service {
namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

fs::path config_dir() { return bluenoise::testing::source_dir() / "config"; }

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Every field different from the defaults, to see which keys a document sets.
ServiceConfig scrambled() {
  ServiceConfig c;
  c.input_root = "in-x";
  c.output_root = "out-x";
  c.max_concurrent_jobs = 77;
  c.threads = 33;
  c.rescan_interval_s = 1.25;
  c.drain_timeout_s = 0.5;
  c.max_attempts = 9;
  c.min_free_bytes = 12345;
  c.log_format = "text";
  c.log_level = "trace";
  c.heartbeat_interval_s = 0.75;
  c.stale_check_interval_s = 99.0;
  c.backoff_initial_s = 0.25;
  c.backoff_max_s = 1.0;
  c.max_input_bytes = 54321;
  c.job.json.max_bytes = 999;
  c.job.json.max_depth = 7;
  c.job.max_target_samples = 5;
  c.job.default_timeout_s = 1.5;
  c.job.max_timeout_s = 2.5;
  c.metrics_file = "m.prom";
  c.instance_id = "scrambled";
  return c;
}

void expect_equal(const ServiceConfig& a, const ServiceConfig& b) {
  EXPECT_EQ(a.input_root, b.input_root);
  EXPECT_EQ(a.output_root, b.output_root);
  EXPECT_EQ(a.max_concurrent_jobs, b.max_concurrent_jobs);
  EXPECT_EQ(a.threads, b.threads);
  EXPECT_EQ(a.rescan_interval_s, b.rescan_interval_s);
  EXPECT_EQ(a.drain_timeout_s, b.drain_timeout_s);
  EXPECT_EQ(a.max_attempts, b.max_attempts);
  EXPECT_EQ(a.min_free_bytes, b.min_free_bytes);
  EXPECT_EQ(a.log_format, b.log_format);
  EXPECT_EQ(a.log_level, b.log_level);
  EXPECT_EQ(a.heartbeat_interval_s, b.heartbeat_interval_s);
  EXPECT_EQ(a.stale_check_interval_s, b.stale_check_interval_s);
  EXPECT_EQ(a.backoff_initial_s, b.backoff_initial_s);
  EXPECT_EQ(a.backoff_max_s, b.backoff_max_s);
  EXPECT_EQ(a.max_input_bytes, b.max_input_bytes);
  EXPECT_EQ(a.job.json.max_bytes, b.job.json.max_bytes);
  EXPECT_EQ(a.job.json.max_depth, b.job.json.max_depth);
  EXPECT_EQ(a.job.max_target_samples, b.job.max_target_samples);
  EXPECT_EQ(a.job.default_timeout_s, b.job.default_timeout_s);
  EXPECT_EQ(a.job.max_timeout_s, b.job.max_timeout_s);
  EXPECT_EQ(a.metrics_file, b.metrics_file);
  EXPECT_EQ(a.instance_id, b.instance_id);
}

/// The JobError apply_config_json throws for `text` (fails the test when it accepts).
JobError config_error(const std::string& text) {
  ServiceConfig config;
  try {
    apply_config_json(text, "c.json", config);
  } catch (const JobError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted: " << text;
  return JobError(FailureKind::Internal, "");
}

// ---------------------------------------------------------------------------------------------

TEST(Config, ServiceJsonHoldsExactlyTheDefaults) {
  const std::string text = read_text(config_dir() / "service.json");
  ASSERT_FALSE(text.empty()) << "config/service.json missing";
  ServiceConfig config = scrambled();
  ASSERT_NO_THROW(apply_config_json(text, "service.json", config));
  expect_equal(config, ServiceConfig{});  // every key present (else a scrambled value survives)

  // ... and nothing else: the keys are the configuration's, plus "$schema".
  const json doc = json::parse(text);
  std::set<std::string> keys;
  for (const auto& [key, value] : doc.items()) keys.insert(key);
  std::set<std::string> expected(config_keys().begin(), config_keys().end());
  // Left out of the example: its default (0) means half of the machine's memory.
  expected.erase("max_memory_bytes");
  EXPECT_EQ(keys, expected);
  EXPECT_EQ(doc.at("job").size(), 5u);
}

TEST(Config, ServiceJsonMatchesTheSchema) {
  const fs::path service = config_dir() / "service.json";
  try {
    const auto verdicts =
        bluenoise::testing::validate_json_schema(config_dir() / "config.schema.json", {service});
    EXPECT_EQ(verdicts.at(service.string()), "VALID");
  } catch (const std::exception& e) {
    FAIL() << e.what();
  }
}

TEST(Config, SchemaAndCodeAgreeOnATable) {
  struct Case {
    std::string text;
    bool code_accepts;
    bool schema_disagrees = false;  ///< a cross-key rule or an integer written as 1.0
  };
  const std::vector<Case> cases = {
      {R"({})", true},
      {R"({"$schema": "./config.schema.json"})", true},
      {R"({"$schema": 1})", false},
      {R"({"threads": 1024, "max_concurrent_jobs": 0})", true},
      {R"({"threads": 1025})", false},
      {R"({"threads": -1})", false},
      {R"({"threads": "4"})", false},
      {R"({"threads": 4.0})", false, true},
      {R"({"max_concurrent_jobs": 1025})", false},
      {R"({"rescan_interval_s": 0})", false},
      {R"({"rescan_interval_s": 0.001})", true},
      {R"({"rescan_interval_s": 86401})", false},
      {R"({"drain_timeout_s": 0})", true},
      {R"({"drain_timeout_s": 3600.5})", false},
      {R"({"max_attempts": 0})", false},
      {R"({"max_attempts": 100})", true},
      {R"({"max_attempts": 101})", false},
      {R"({"min_free_bytes": 0})", true},
      {R"({"min_free_bytes": 18446744073709551615})", true},
      {R"({"min_free_bytes": -1})", false},
      {R"({"log_format": "xml"})", false},
      {R"({"log_format": "text"})", true},
      {R"({"log_level": "verbose"})", false},
      {R"({"log_level": "critical"})", true},
      {R"({"log_level": "INFO"})", false},
      {R"({"heartbeat_interval_s": 0.001})", false},
      {R"({"heartbeat_interval_s": 0.01})", true},
      {R"({"stale_check_interval_s": 86400})", true},
      {R"({"stale_check_interval_s": 0})", false},
      {R"({"backoff_initial_s": 0, "backoff_max_s": 86400})", true},
      {R"({"backoff_max_s": -1})", false},
      {R"({"max_input_bytes": 0})", false},
      {R"({"max_input_bytes": 1})", true},
      {R"({"metrics_file": "/var/lib/node_exporter/bluenoise.prom"})", true},
      {R"({"metrics_file": false})", false},
      {R"({"instance_id": ""})", true},
      {R"({"instance_id": "worker-1.a_b"})", true},
      {R"({"instance_id": ".."})", false},
      {R"({"instance_id": "a/b"})", false},
      {R"({"instance_id": ".hidden"})", false},
      {"{\"instance_id\": \"" + std::string(64, 'i') + "\"}", true},
      {"{\"instance_id\": \"" + std::string(65, 'i') + "\"}", false},
      {R"({"input_root": ""})", false},
      {R"({"input_root": "/data/in", "output_root": "/data/out"})", true},
      {R"({"output_root": null})", false},
      {R"({"job": {}})", true},
      {R"({"job": 1})", false},
      {R"({"job": {"max_job_bytes": 16777216, "max_json_depth": 2}})", true},
      {R"({"job": {"max_job_bytes": 16777217}})", false},
      {R"({"job": {"max_job_bytes": 0}})", false},
      {R"({"job": {"max_json_depth": 1}})", false},
      {R"({"job": {"max_json_depth": 1001}})", false},
      {R"({"job": {"max_target_samples": 1000000000}})", true},
      {R"({"job": {"max_target_samples": 1000000001}})", false},
      {R"({"job": {"max_timeout_s": 0}})", false},
      {R"({"job": {"default_timeout_s": 60, "max_timeout_s": 120}})", true},
      {R"({"job": {"default_timeout_s": 700}})", true},  // <= the default max 86400
      {R"({"job": {"default_timeout_s": 200, "max_timeout_s": 100}})", false, true},
      {R"({"job": {"timeout": 1}})", false},
      {R"({"Threads": 4})", false},
      {R"([])", false},
  };
  const fs::path dir = bluenoise::testing::fresh_temp_dir("config-schema");
  std::vector<fs::path> files;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(cases[i].text);
    ServiceConfig config;
    bool accepted = true;
    try {
      apply_config_json(cases[i].text, "c.json", config);
    } catch (const JobError& e) {
      accepted = false;
      EXPECT_EQ(e.kind(), FailureKind::BadJob) << e.what();
      EXPECT_EQ(std::string(e.what()).rfind("c.json: ", 0), 0u) << e.what();
    }
    EXPECT_EQ(accepted, cases[i].code_accepts);
    files.push_back(dir / ("config-" + std::to_string(i) + ".json"));
    std::ofstream(files.back(), std::ios::binary) << cases[i].text;
  }
  std::map<std::string, std::string> verdicts;
  try {
    verdicts = bluenoise::testing::validate_json_schema(config_dir() / "config.schema.json", files);
  } catch (const std::exception& e) {
    FAIL() << e.what();
  }
  for (std::size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(cases[i].text);
    const std::string& verdict = verdicts.at(files[i].string());
    const bool schema_valid = verdict == "VALID";
    if (cases[i].schema_disagrees) {
      EXPECT_TRUE(schema_valid) << verdict;
      EXPECT_FALSE(cases[i].code_accepts);
    } else {
      EXPECT_EQ(schema_valid, cases[i].code_accepts) << verdict;
    }
  }
  fs::remove_all(dir);
}

TEST(Config, UnknownKeysAreErrors) {
  const JobError top = config_error(R"({"threads": 2, "max_jobs": 4})");
  EXPECT_EQ(top.kind(), FailureKind::BadJob);
  EXPECT_NE(std::string(top.what()).find("c.json: unknown key 'max_jobs' at the top level"),
            std::string::npos)
      << top.what();
  EXPECT_NE(std::string(top.what()).find("max_concurrent_jobs"), std::string::npos)
      << "the message lists the allowed keys: " << top.what();
  const JobError nested = config_error(R"({"job": {"max_bytes": 4}})");
  EXPECT_NE(std::string(nested.what())
                .find("c.json: unknown key 'max_bytes' in job (allowed: max_job_bytes, "
                      "max_json_depth, max_target_samples, default_timeout_s, max_timeout_s)"),
            std::string::npos)
      << nested.what();
}

TEST(Config, WrongTypesNameTheKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"input_root": 1})", "c.json: input_root must be a string, not 1"},
      {R"({"max_concurrent_jobs": "4"})",
       "c.json: max_concurrent_jobs must be an integer in [0, 1024], not \"4\""},
      {R"({"threads": 2.5})", "c.json: threads must be an integer in [0, 1024], not 2.5"},
      {R"({"rescan_interval_s": "5"})", "c.json: rescan_interval_s must be a number in (0, 86400]"},
      {R"({"drain_timeout_s": true})", "c.json: drain_timeout_s must be a number in [0, 3600]"},
      {R"({"max_attempts": null})",
       "c.json: max_attempts must be an integer in [1, 100], not null"},
      {R"({"min_free_bytes": 1.5})", "c.json: min_free_bytes must be an integer in [0, "},
      {R"({"log_format": 1})", "c.json: log_format must be \"json\" or \"text\", not 1"},
      {R"({"log_level": "verbose"})",
       "c.json: log_level must be one of \"trace\", \"debug\", \"info\", \"warn\", \"error\", "
       "\"critical\", \"off\", not \"verbose\""},
      {R"({"heartbeat_interval_s": []})", "heartbeat_interval_s must be a number in [0.01, 3600]"},
      {R"({"stale_check_interval_s": {}})", "stale_check_interval_s must be a number"},
      {R"({"backoff_initial_s": "1"})", "backoff_initial_s must be a number in [0, 86400]"},
      {R"({"backoff_max_s": false})", "backoff_max_s must be a number in [0, 86400]"},
      {R"({"max_input_bytes": 0})", "c.json: max_input_bytes must be at least 1, not 0"},
      {R"({"metrics_file": 0})", "c.json: metrics_file must be a string"},
      {R"({"instance_id": 7})", "c.json: instance_id must be a string"},
      {R"({"instance_id": ".."})", "c.json: instance_id must be empty or 1-64 characters"},
      {R"({"job": []})", "c.json: job must be an object, not an array"},
      {R"({"job": {"max_job_bytes": "1"}})",
       "c.json: job.max_job_bytes must be an integer in [1, 16777216], not \"1\""},
      {R"({"job": {"max_json_depth": 1}})",
       "c.json: job.max_json_depth must be an integer in [2, 1000], not 1"},
      {R"({"job": {"max_target_samples": 0}})",
       "c.json: job.max_target_samples must be an integer in [1, 1000000000], not 0"},
      {R"({"job": {"default_timeout_s": 0}})",
       "c.json: job.default_timeout_s must be a number in (0, 604800], not 0"},
      {R"({"job": {"max_timeout_s": "1"}})", "c.json: job.max_timeout_s must be a number"},
      {R"({"job": {"default_timeout_s": 200, "max_timeout_s": 100}})",
       "c.json: job.default_timeout_s (200) must not exceed job.max_timeout_s (100)"},
      // Numbers in their shortest form, never std::to_string's fixed six digits (0.000000).
      {R"({"job": {"default_timeout_s": 2.5, "max_timeout_s": 1e-9}})",
       "c.json: job.default_timeout_s (2.5) must not exceed job.max_timeout_s (1e-09)"},
      {R"({"$schema": {}})", "c.json: $schema must be a string"},
      {R"([1])", "c.json: the document must be a JSON object, not an array"},
      {R"({"a": 1, "a": 1})", "c.json: duplicate key 'a' at the top level"},
  };
  for (const auto& [text, message] : cases) {
    SCOPED_TRACE(text);
    const JobError e = config_error(text);
    EXPECT_EQ(e.kind(), FailureKind::BadJob);
    EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
  }
}

TEST(Config, NotJsonIsNotAJob) {
  EXPECT_EQ(config_error("").kind(), FailureKind::NotAJob);
  EXPECT_EQ(config_error("{\"threads\": 2").kind(), FailureKind::NotAJob);
  EXPECT_EQ(config_error("{} {}").kind(), FailureKind::NotAJob);
  EXPECT_EQ(config_error("{\"threads\": 2} // comment").kind(), FailureKind::NotAJob);
  EXPECT_EQ(config_error(std::string(1024 * 1024 + 1, ' ') + "{}").kind(), FailureKind::NotAJob);
  std::string deep = "{\"job\": ";
  for (int i = 0; i < 16; ++i) deep += "[";
  EXPECT_NE(std::string(config_error(deep).what()).find("nested deeper than 16 levels"),
            std::string::npos);
}

TEST(Config, PartialOverrideKeepsTheOtherValues) {
  ServiceConfig config;
  apply_config_json(R"({"threads": 4, "log_format": "text", "job": {"max_target_samples": 50}})",
                    "c.json", config);
  ServiceConfig expected;
  expected.threads = 4;
  expected.log_format = "text";
  expected.job.max_target_samples = 50;
  expect_equal(config, expected);

  // A second document applies over the first.
  apply_config_json(R"({"max_attempts": 5, "job": {"max_json_depth": 8}})", "d.json", config);
  expected.max_attempts = 5;
  expected.job.json.max_depth = 8;
  expect_equal(config, expected);
}

TEST(Config, EveryKeyIsRead) {
  ServiceConfig config;
  apply_config_json(R"({
    "input_root": "/in", "output_root": "/out", "max_concurrent_jobs": 3, "threads": 6,
    "rescan_interval_s": 1.5, "drain_timeout_s": 0, "max_attempts": 2,
    "min_free_bytes": 18446744073709551615, "log_format": "text", "log_level": "off",
    "heartbeat_interval_s": 0.01, "stale_check_interval_s": 86400, "backoff_initial_s": 0,
    "backoff_max_s": 86400, "max_input_bytes": 1, "metrics_file": "m.prom",
    "instance_id": "w-1",
    "job": {"max_job_bytes": 1, "max_json_depth": 1000, "max_target_samples": 1000000000,
            "default_timeout_s": 604800, "max_timeout_s": 604800}})",
                    "c.json", config);
  EXPECT_EQ(config.input_root, "/in");
  EXPECT_EQ(config.output_root, "/out");
  EXPECT_EQ(config.max_concurrent_jobs, 3u);
  EXPECT_EQ(config.threads, 6);
  EXPECT_EQ(config.rescan_interval_s, 1.5);
  EXPECT_EQ(config.drain_timeout_s, 0.0);
  EXPECT_EQ(config.max_attempts, 2);
  EXPECT_EQ(config.min_free_bytes, std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(config.log_format, "text");
  EXPECT_EQ(config.log_level, "off");
  EXPECT_EQ(config.heartbeat_interval_s, 0.01);
  EXPECT_EQ(config.stale_check_interval_s, 86400.0);
  EXPECT_EQ(config.backoff_initial_s, 0.0);
  EXPECT_EQ(config.backoff_max_s, 86400.0);
  EXPECT_EQ(config.max_input_bytes, 1u);
  EXPECT_EQ(config.metrics_file, "m.prom");
  EXPECT_EQ(config.instance_id, "w-1");
  EXPECT_EQ(config.job.json.max_bytes, 1u);
  EXPECT_EQ(config.job.json.max_depth, 1000);
  EXPECT_EQ(config.job.max_target_samples, 1'000'000'000u);
  EXPECT_EQ(config.job.default_timeout_s, 604800.0);
  EXPECT_EQ(config.job.max_timeout_s, 604800.0);
}

TEST(Config, AFailedDocumentChangesNothing) {
  ServiceConfig config;
  EXPECT_THROW(apply_config_json(R"({"threads": 4, "max_attempts": 0})", "c.json", config),
               JobError);
  EXPECT_EQ(config.threads, 0);
  expect_equal(config, ServiceConfig{});
}

TEST(Config, LoadConfigFile) {
  const fs::path dir = bluenoise::testing::fresh_temp_dir("config-load");
  const fs::path missing = dir / "missing.json";
  try {
    (void)load_config_file(missing.string());
    ADD_FAILURE() << "missing file accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InputMissing);
    EXPECT_NE(std::string(e.what()).find("cannot open config file '" + missing.string() + "'"),
              std::string::npos)
        << e.what();
  }

  const fs::path bad = dir / "bad.json";
  std::ofstream(bad) << R"({"threads": 4, "thread": 5})";
  try {
    (void)load_config_file(bad.string());
    ADD_FAILURE() << "unknown key accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::Usage);
    EXPECT_EQ(std::string(e.what()).rfind(bad.string() + ": unknown key 'thread'", 0), 0u)
        << e.what();
  }

  const fs::path broken = dir / "broken.json";
  std::ofstream(broken) << R"({"threads": )";
  try {
    (void)load_config_file(broken.string());
    ADD_FAILURE() << "broken JSON accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::Usage);
    EXPECT_NE(std::string(e.what()).find("not valid JSON"), std::string::npos) << e.what();
  }

  const fs::path big = dir / "big.json";
  std::ofstream(big) << std::string(3 * 1024 * 1024, ' ') << "{}";
  try {
    (void)load_config_file(big.string());
    ADD_FAILURE() << "3 MiB config accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::Usage);
    EXPECT_NE(std::string(e.what()).find("limit of 1048576 bytes"), std::string::npos) << e.what();
  }

  try {
    (void)load_config_file(dir.string());
    ADD_FAILURE() << "directory accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::Usage);
  }

  const fs::path good = dir / "good.json";
  std::ofstream(good) << R"({"threads": 4, "job": {"max_target_samples": 77}})";
  const ServiceConfig config = load_config_file(good.string());
  EXPECT_EQ(config.threads, 4);
  EXPECT_EQ(config.job.max_target_samples, 77u);
  EXPECT_EQ(config.max_attempts, ServiceConfig{}.max_attempts);  // over the built-in defaults

  const ServiceConfig shipped = load_config_file((config_dir() / "service.json").string());
  expect_equal(shipped, ServiceConfig{});
  fs::remove_all(dir);
}

TEST(Config, EffectiveConcurrencyAndThreads) {
  const auto cores = std::max(1u, std::thread::hardware_concurrency());
  ServiceConfig config;
  EXPECT_EQ(effective_concurrency(config), cores);
  EXPECT_EQ(effective_threads(config), static_cast<int>(cores));
  config.max_concurrent_jobs = 5;
  config.threads = 7;
  EXPECT_EQ(effective_concurrency(config), 5u);
  EXPECT_EQ(effective_threads(config), 7);
}

}  // namespace
}  // namespace bluenoise::service
