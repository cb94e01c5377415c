// `constellation verify --tier quick|full [--shard i/N] [--out DIR] [--seed S]
// [--mutate NAME|list] [--merge DIR ...]`: the statistical verification study (
// verify/README.md explains how to read a verdict). Exit 0 only when every property holds;
// 1 when one fails (or, with --mutate, when the mutation is caught).
#include <fmt/format.h>
#include <omp.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "command.hpp"
#include "constellation/error.hpp"
#include "constellation/verify/mutation.hpp"
#include "constellation/verify/study.hpp"

namespace constellation::app {
namespace {

struct VerifyCli {
  std::string tier = "quick";
  std::string shard;
  std::string out = "reports/verify";
  std::uint64_t seed = 20261213;
  std::string mutate;
  std::vector<std::string> merge;
  int cases = -1;
  int threads = 0;
  std::string source_dir = ".";
};

int run(const VerifyCli& c) {
  using namespace constellation::verify;
  if (c.mutate == "list") {
    std::cout << json(mutation_names()).dump() << '\n';
    return kExitOk;
  }
  if (c.threads < 0) throw InvalidInput("--threads must be ≥ 0");
  if (c.threads > 0) omp_set_num_threads(c.threads);
  StudyOptions o;
  o.tier = tier_from_string(c.tier);
  o.seed = c.seed;
  o.out = c.out;
  o.mutation = mutation_from_string(c.mutate);
  o.max_cases = c.cases;
  o.source_dir = c.source_dir;
  o.progress = isatty(fileno(stderr)) != 0;
  if (!c.shard.empty()) std::tie(o.shard_index, o.shard_count) = parse_shard(c.shard);
  if (const std::string why = o.validate(); !why.empty()) throw InvalidInput(why);
  StudySummary s;
  if (!c.merge.empty()) {
    std::vector<std::filesystem::path> dirs(c.merge.begin(), c.merge.end());
    s = merge_study(dirs, o);
  } else {
    // The cases load their networks from <source-dir>/datasets: a wrong folder would turn
    // every case into an error after minutes of work instead of one message now.
    std::error_code ec;
    if (!std::filesystem::is_directory(o.source_dir / "datasets", ec))
      throw InvalidInput(fmt::format(
          "--source-dir: '{}' has no datasets/ folder (give the repository's root)", c.source_dir));
    s = run_study(o);
  }
  std::cout << s.text;
  return s.pass ? kExitOk : kExitFailure;
}

const RegisterCommand kRegister{Command{
    "verify",
    "statistical verification study: leaf probabilities, sampler laws, soundness, "
    "completeness, estimator accuracy, reproducibility (exit 0 only when every property holds)",
    [](CLI::App& app) -> std::function<int()> {
      auto c = std::make_shared<VerifyCli>();
      app.add_option("--tier", c->tier, "quick (CI, < 5 min on 2 cores) or full (the study)")
          ->check(CLI::IsMember({"quick", "full"}))
          ->capture_default_str();
      app.add_option("--shard", c->shard, "run the cases with index % N == i (i/N)");
      app.add_option("--out", c->out, "output directory (case files and summaries)")
          ->capture_default_str();
      app.add_option("--seed", c->seed, "study seed (cases and every random stream)")
          ->capture_default_str();
      app.add_option("--mutate", c->mutate,
                     "run against a deliberately broken variant; 'list' prints the names");
      app.add_option("--merge", c->merge,
                     "summarise the case files found under these directories (shards)");
      app.add_option("--threads", c->threads, "OpenMP threads (0: the default)")
          ->capture_default_str();
      app.add_option("--source-dir", c->source_dir,
                     "repository root, for datasets/ (default: the working directory)")
          ->capture_default_str();
      app.add_option("--cases", c->cases, "")->group("");  // hidden: the first N cases only
      return [c] { return run(*c); };
    }}};

}  // namespace
}  // namespace constellation::app
