#include "constellation/verify/study.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>

#include "constellation/build_info.hpp"
#include "constellation/error.hpp"
#include "constellation/json_util.hpp"
#include "constellation/normal.hpp"
#include "constellation/verify/stats.hpp"

namespace constellation::verify {
namespace {

json case_key(const CaseSpec& spec, const StudyOptions& o) {
  return {{"case_id", spec.id},
          {"seed", o.seed},
          {"git_sha", std::string(build_info().git_sha)},
          {"tier", std::string(to_string(o.tier))},
          {"mutation", std::string(to_string(o.mutation))}};
}

std::string run_label(const StudyOptions& o) {
  std::string s = fmt::format("{}-seed{}", to_string(o.tier), o.seed);
  if (o.mutation != Mutation::kNone) s += "-" + std::string(to_string(o.mutation));
  return s;
}

void progress_bar(int done, int total, const std::string& current) {
  const int width = 30;
  const int filled = total > 0 ? done * width / total : width;
  std::fprintf(stderr, "\r[%s%s] %d/%d %-40.40s", std::string(filled, '#').c_str(),
               std::string(width - filled, ' ').c_str(), done, total, current.c_str());
  if (done == total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

std::string csv_escape(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// The effect a test of the given power record detects with probability ≥ 80 % at level α:
// z-tests ("relative": a relative error ε moves z by ε / sd) need ε ≥ (q_{1−α/2} + q_{0.8})·sd,
// with Student-t quantiles when the sd was estimated from `dof` degrees of freedom. Two-sample
// KS ("cdf_distance", n and m draws): the critical distance c = √(−ln(α/2)/2)·√((n+m)/(nm))
// (the Dvoretzky–Kiefer–Wolfowitz–Massart bound of the null quantile), plus each empirical
// CDF's deviation exceeded with probability ≤ 10 % (again DKW–Massart), so that a true sup
// distance Δ ≥ c + t_n + t_m is detected with probability ≥ 80 %.
double detectable_effect(const json& power, double alpha) {
  const std::string unit = power.value("unit", "");
  if (unit == "relative") {
    const double sd = number_from_json(power.at("sd"), "power.sd", true);
    if (!std::isfinite(sd) || sd <= 0.0) return std::numeric_limits<double>::quiet_NaN();
    if (power.contains("dof")) {
      const boost::math::students_t t(power["dof"].get<int>());
      return (boost::math::quantile(boost::math::complement(t, alpha / 2.0)) +
              boost::math::quantile(t, 0.8)) *
             sd;
    }
    return (-normal_quantile(alpha / 2.0) + normal_quantile(0.8)) * sd;
  }
  if (unit == "cdf_distance") {
    const double n = power.at("n").get<double>(), m = power.at("m").get<double>();
    if (n < 1 || m < 1) return std::numeric_limits<double>::quiet_NaN();
    const double t_n = std::sqrt(std::log(20.0) / (2.0 * n));
    const double t_m = std::sqrt(std::log(20.0) / (2.0 * m));
    return std::sqrt(-std::log(alpha / 2.0) / 2.0) * std::sqrt((n + m) / (n * m)) + t_n + t_m;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

double quantile_of_sorted(const std::vector<double>& v, double q) {
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1.0 - f) + v[i + 1] * f : v[i];
}

json power_json(std::map<std::string, std::vector<double>> by_unit, double alpha) {
  json j = {{"power", 0.8}, {"alpha_per_test", alpha}};
  for (auto& [unit, v] : by_unit) {
    if (v.empty()) continue;
    std::sort(v.begin(), v.end());
    j[unit] = {{"tests", v.size()},
               {"best", v.front()},
               {"q10", quantile_of_sorted(v, 0.1)},
               {"median", quantile_of_sorted(v, 0.5)},
               {"q90", quantile_of_sorted(v, 0.9)}};
  }
  return j;
}

}  // namespace

std::string StudyOptions::validate() const {
  if (shard_count < 1) return fmt::format("shard count must be ≥ 1, got {}", shard_count);
  if (shard_index < 0 || shard_index >= shard_count)
    return fmt::format("shard index must be in [0, {}), got {}", shard_count, shard_index);
  if (max_cases == 0 || max_cases < -1) return fmt::format("cases must be ≥ 1, got {}", max_cases);
  return {};
}

std::pair<int, int> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  int i = -1, n = -1;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    std::size_t used = 0;
    i = std::stoi(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("index");
    const std::string rest = text.substr(slash + 1);
    n = std::stoi(rest, &used);
    if (used != rest.size()) throw std::invalid_argument("count");
  } catch (const std::exception&) {
    throw InvalidInput(fmt::format("--shard: expected i/N (e.g. 0/4), got '{}'", text));
  }
  if (n < 1 || i < 0 || i >= n)
    throw InvalidInput(fmt::format("--shard: need 0 ≤ i < N, got '{}'", text));
  return {i, n};
}

std::filesystem::path cases_dir(const StudyOptions& o) { return o.out / "cases" / run_label(o); }

std::string summary_stem(const StudyOptions& o, bool sharded) {
  std::string s = fmt::format("summary-{}", to_string(o.tier));
  if (o.mutation != Mutation::kNone) s += "-" + std::string(to_string(o.mutation));
  if (sharded) s += fmt::format("-shard{}of{}", o.shard_index, o.shard_count);
  return s;
}

namespace {

// One test or check of one case: a row of the CSV.
struct Row {
  std::string case_id, property, name, kind;
  double statistic = 0, p = 1;
  std::int64_t checked = 0, violations = 0;
  double detectable = std::numeric_limits<double>::quiet_NaN();  // at 80 % power
  std::string effect_unit;
  json power;  // the test's power record (details.power), if any
};

// The rows of every case file, with the run's p-values (in row order) and totals.
struct CaseRows {
  std::vector<Row> rows;
  std::vector<double> pvals;
  int ok = 0, errors = 0;
  json error_cases = json::array();
  double total_ms = 0.0, mc_seconds = 0.0;
  std::int64_t mc_draws = 0;
  std::map<std::string, double> timing;  // ms by step, summed over cases
};

CaseRows collect_rows(const std::vector<json>& case_files) {
  CaseRows c;
  for (const json& f : case_files) {
    const CaseRun r = case_run_from_json(f.at("result"));
    const std::string id = f.at("key").at("case_id").get<std::string>();
    if (r.status == "ok") {
      ++c.ok;
    } else {
      ++c.errors;
      c.error_cases.push_back({{"case", id}, {"message", r.message}});
    }
    const auto new_row = [&id](const std::string& property, const std::string& name,
                               const char* kind) {
      Row row;
      row.case_id = id;
      row.property = property;
      row.name = name;
      row.kind = kind;
      return row;
    };
    for (const TestRecord& t : r.tests) {
      Row row = new_row(t.property, t.name, "test");
      row.statistic = t.statistic;
      row.p = t.p_value;
      if (t.details.contains("power")) {
        row.power = t.details["power"];
        row.effect_unit = row.power.value("unit", "");
      }
      c.rows.push_back(std::move(row));
      c.pvals.push_back(t.p_value);
    }
    for (const CheckRecord& k : r.checks) {
      Row row = new_row(k.property, k.name, "check");
      row.checked = k.checked;
      row.violations = k.violations;
      c.rows.push_back(std::move(row));
    }
    for (const auto& [k, v] : r.timing_ms.items()) c.timing[k] += v.get<double>();
    c.total_ms += r.timing_ms.value("total", 0.0);
    if (r.measurements.contains("mc_seconds")) {
      c.mc_seconds += r.measurements["mc_seconds"].get<double>();
      c.mc_draws += r.measurements["mc_proposals"].get<std::int64_t>();
    }
  }
  return c;
}

// A property's tally over the run.
struct PropertyTally {
  int tests = 0, checks = 0, rejected = 0, discoveries = 0;
  std::int64_t checked = 0, violations = 0;
  double min_p = 1.0, min_holm = 1.0;
  json failures = json::array();
  std::map<std::string, std::vector<double>> detectable;  // by effect unit
  bool tested() const { return tests + checks > 0; }
  bool holds() const { return rejected == 0 && violations == 0; }
};

// Holm-adjusted verdicts per test (holm, bh: adjusted p-values in the order of the test rows).
std::map<std::string, PropertyTally> tally_properties(const std::vector<Row>& rows,
                                                      const std::vector<double>& holm,
                                                      const std::vector<double>& bh) {
  std::map<std::string, PropertyTally> props;
  for (const std::string& p : property_names()) props[p];
  std::size_t ti = 0;
  for (const Row& r : rows) {
    PropertyTally& P = props[r.property];
    if (r.kind == "test") {
      ++P.tests;
      if (std::isfinite(r.detectable)) P.detectable[r.effect_unit].push_back(r.detectable);
      P.min_p = std::min(P.min_p, r.p);
      P.min_holm = std::min(P.min_holm, holm[ti]);
      if (holm[ti] <= kFamilyWiseAlpha) {
        ++P.rejected;
        if (P.failures.size() < 10)
          P.failures.push_back({{"case", r.case_id},
                                {"test", r.name},
                                {"p_value", r.p},
                                {"holm", holm[ti]},
                                {"statistic", json_number(r.statistic)}});
      }
      if (bh[ti] <= kFalseDiscoveryRate) ++P.discoveries;
      ++ti;
    } else {
      ++P.checks;
      P.checked += r.checked;
      P.violations += r.violations;
      if (r.violations > 0 && P.failures.size() < 10)
        P.failures.push_back({{"case", r.case_id},
                              {"check", r.name},
                              {"violations", r.violations},
                              {"checked", r.checked}});
    }
  }
  return props;
}

json properties_json(const std::map<std::string, PropertyTally>& props, double alpha_per_test) {
  json pj = json::object();
  for (const auto& [name, P] : props)
    pj[name] = {{"holds", P.holds()},
                {"tested", P.tested()},
                {"tests", P.tests},
                {"rejected_holm", P.rejected},
                {"bh_discoveries", P.discoveries},
                {"min_p_value", P.min_p},
                {"min_holm_p_value", P.min_holm},
                {"checks", P.checks},
                {"checked", P.checked},
                {"violations", P.violations},
                {"failures", P.failures},
                {"power", power_json(P.detectable, alpha_per_test)}};
  return pj;
}

// The KS test of all p-values against U(0, 1) and their deciles (from 10 p-values on).
struct Uniformity {
  json record;
  bool uniform = true;
};
Uniformity p_value_uniformity(const std::vector<double>& pvals) {
  Uniformity u;
  u.record = {{"count", pvals.size()}};
  if (pvals.size() < 10) return u;
  const stats::KsResult k = stats::ks_uniform(pvals);
  std::vector<int> hist(10, 0);
  for (double p : pvals) ++hist[std::min(9, static_cast<int>(p * 10.0))];
  u.uniform = k.p_value >= kUniformityAlpha;
  u.record["ks_statistic"] = k.statistic;
  u.record["ks_p_value"] = k.p_value;
  u.record["ks_method"] = std::string(stats::to_string(k.method));
  u.record["histogram_deciles"] = hist;
  u.record["uniform_at_1e-3"] = u.uniform;
  return u;
}

struct Verdict {
  bool pass = false;
  json failed = json::array();
};
Verdict verdict_of(const CaseRows& c, std::size_t case_count,
                   const std::map<std::string, PropertyTally>& props, bool uniform) {
  Verdict v;
  v.pass = c.errors == 0 && case_count > 0;
  for (const auto& [name, P] : props)
    if (!P.holds()) {
      v.pass = false;
      v.failed.push_back(name);
    }
  if (!uniform) {
    v.pass = false;
    v.failed.push_back("p_value_uniformity");
  }
  return v;
}

json summary_json(const CaseRows& c, std::size_t case_count, const StudyOptions& o,
                  const std::string& label, json properties, json p_values, const Verdict& v) {
  json s;
  s["schema_version"] = kVerifySchemaVersion;
  s["command"] = "verify";
  s["tool"] = tool_json();
  s["run"] = label;
  s["tier"] = std::string(to_string(o.tier));
  s["seed"] = o.seed;
  s["mutation"] = std::string(to_string(o.mutation));
  s["shard"] = {{"index", o.shard_index}, {"count", o.shard_count}};
  s["cases"] = {
      {"total", case_count}, {"ok", c.ok}, {"error", c.errors}, {"errors", c.error_cases}};
  s["multiple_testing"] = {{"correction", "holm"},
                           {"family_wise_alpha", kFamilyWiseAlpha},
                           {"bh_fdr", kFalseDiscoveryRate},
                           {"uniformity_alpha", kUniformityAlpha}};
  s["properties"] = std::move(properties);
  s["p_values"] = std::move(p_values);
  s["verdict"] = {{"pass", v.pass}, {"failed", v.failed}};
  s["timing"] = {{"case_seconds_total", c.total_ms / 1000.0},
                 {"ground_truth_mc_draws", c.mc_draws},
                 {"ground_truth_mc_seconds", c.mc_seconds},
                 {"ground_truth_mc_draws_per_second",
                  c.mc_seconds > 0 ? static_cast<double>(c.mc_draws) / c.mc_seconds : 0.0}};
  json tj = json::object();
  for (const auto& [k, t] : c.timing) tj[k] = t / 1000.0;
  s["timing"]["seconds_by_step"] = tj;
  return s;
}

// The one-screen stdout summary (verify/README.md, "How to read a verdict").
std::string summary_text(const CaseRows& c, std::size_t case_count, const StudyOptions& o,
                         const std::string& label,
                         const std::map<std::string, PropertyTally>& props, double alpha_per_test,
                         const json& pv, bool uniform, const std::vector<double>& bh,
                         const Verdict& v) {
  std::ostringstream txt;
  txt << fmt::format("constellation verify: {} ({} cases: {} ok, {} error){}\n", label, case_count,
                     c.ok, c.errors,
                     o.shard_count > 1 ? fmt::format(", shard {}/{}", o.shard_index, o.shard_count)
                                       : std::string());
  txt << fmt::format("{:<20} {:>6} {:>6} {:>8} {:>10} {:>8} {:>10}  {}\n", "property", "tests",
                     "reject", "checks", "checked", "violate", "min holm p", "verdict");
  for (const auto& [name, P] : props)
    txt << fmt::format("{:<20} {:>6} {:>6} {:>8} {:>10} {:>8} {:>10.3g}  {}\n", name, P.tests,
                       P.rejected, P.checks, P.checked, P.violations, P.min_holm,
                       !P.tested() ? "untested"
                       : P.holds() ? "holds"
                                   : "FAILS");
  txt << fmt::format(
      "power: effect detected with probability ≥ 80 % at α/K = {:.3g} per test "
      "(median over tests; best in brackets)\n",
      alpha_per_test);
  for (const auto& [name, P] : props)
    for (const auto& [unit, d] : P.detectable) {
      const json q = power_json({{unit, d}}, alpha_per_test)[unit];
      txt << fmt::format("  {:<20} {:<13} {:>5} tests: {:.3g} [{:.3g}]{}\n", name,
                         unit == "relative" ? "relative err" : "cdf distance", d.size(),
                         q["median"].get<double>(), q["best"].get<double>(),
                         unit == "relative" ? " (relative error of the tested probability)"
                                            : " (sup |F − G| between the laws)");
    }
  if (pv.contains("ks_p_value"))
    txt << fmt::format(
        "p-values: {} tests, KS vs uniform D = {:.4f}, p = {:.3g} ({}); Holm at α = {}, BH "
        "discoveries at {}: {}\n",
        c.pvals.size(), pv["ks_statistic"].get<double>(), pv["ks_p_value"].get<double>(),
        uniform ? "uniform" : "NOT uniform", kFamilyWiseAlpha, kFalseDiscoveryRate,
        std::count_if(bh.begin(), bh.end(), [](double q) { return q <= kFalseDiscoveryRate; }));
  txt << fmt::format("ground truth: {:.3g} draws in {:.1f} s ({:.3g} draws/s); cases {:.1f} s\n",
                     static_cast<double>(c.mc_draws), c.mc_seconds,
                     c.mc_seconds > 0 ? static_cast<double>(c.mc_draws) / c.mc_seconds : 0.0,
                     c.total_ms / 1000.0);
  for (const json& e : c.error_cases)
    txt << fmt::format("error in {}: {}\n", e["case"].get<std::string>(),
                       e["message"].get<std::string>());
  txt << fmt::format("verdict: {}{}\n", v.pass ? "PASS" : "FAIL",
                     v.pass ? std::string() : " (" + v.failed.dump() + ")");
  return txt.str();
}

// The tidy CSV: one row per test or check with its raw, Holm and BH p-values.
void write_csv(const std::filesystem::path& csv, const std::vector<Row>& rows,
               const std::vector<double>& holm, const std::vector<double>& bh) {
  const std::filesystem::path tmp = csv.string() + ".tmp";
  std::ofstream out(tmp);
  out << "case,property,kind,name,statistic,p_value,holm_p_value,bh_q_value,checked,"
         "violations,detectable_effect_80,effect_unit\n";
  std::size_t k = 0;
  for (const Row& r : rows) {
    if (r.kind == "test") {
      out << fmt::format("{},{},test,{},{},{},{},{},,,{},{}\n", csv_escape(r.case_id), r.property,
                         csv_escape(r.name), r.statistic, r.p, holm[k], bh[k],
                         std::isfinite(r.detectable) ? fmt::format("{}", r.detectable) : "",
                         r.effect_unit);
      ++k;
    } else {
      out << fmt::format("{},{},check,{},,,,,{},{},,\n", csv_escape(r.case_id), r.property,
                         csv_escape(r.name), r.checked, r.violations);
    }
  }
  out.close();
  std::filesystem::rename(tmp, csv);
}

}  // namespace

StudySummary summarize(const std::vector<json>& case_files, const StudyOptions& o,
                       const std::string& label) {
  CaseRows c = collect_rows(case_files);
  // Power (docs/design.md §6): the effect each test detects with probability ≥ 80 % at the
  // per-test level α/K (Bonferroni; Holm rejects whatever Bonferroni does). Computed here, where
  // the number of tests K is known.
  const double alpha_per_test =
      kFamilyWiseAlpha / static_cast<double>(std::max<std::size_t>(1, c.pvals.size()));
  for (Row& r : c.rows)
    if (!r.power.is_null()) r.detectable = detectable_effect(r.power, alpha_per_test);
  const std::vector<double> holm = stats::holm_adjust(c.pvals);
  const std::vector<double> bh = stats::benjamini_hochberg_adjust(c.pvals);
  const std::map<std::string, PropertyTally> props = tally_properties(c.rows, holm, bh);
  const Uniformity u = p_value_uniformity(c.pvals);
  const Verdict v = verdict_of(c, case_files.size(), props, u.uniform);
  const json s = summary_json(c, case_files.size(), o, label,
                              properties_json(props, alpha_per_test), u.record, v);
  const std::string text = summary_text(c, case_files.size(), o, label, props, alpha_per_test,
                                        u.record, u.uniform, bh, v);
  const std::filesystem::path stem = o.out / summary_stem(o, o.shard_count > 1);
  write_json_file(std::filesystem::path(stem.string() + ".json"), s);
  write_csv(stem.string() + ".csv", c.rows, holm, bh);
  return {s, text, v.pass};
}

StudySummary run_study(const StudyOptions& o) {
  if (const std::string why = o.validate(); !why.empty())
    throw InvalidInput("verify options: " + why);
  std::vector<CaseSpec> cases = generate_cases(o.tier, o.seed);
  if (o.max_cases > 0 && static_cast<std::size_t>(o.max_cases) < cases.size())
    cases.resize(static_cast<std::size_t>(o.max_cases));
  std::vector<CaseSpec> mine;
  for (const CaseSpec& c : cases)
    if (c.index % o.shard_count == o.shard_index) mine.push_back(c);
  RunContext ctx;
  ctx.tier = o.tier;
  ctx.seed = o.seed;
  ctx.mutation = o.mutation;
  ctx.source_dir = o.source_dir;
  ctx.budget = budget_for(o.tier);
  const std::filesystem::path dir = cases_dir(o);
  std::filesystem::create_directories(dir);
  std::vector<json> files;
  int done = 0;
  for (const CaseSpec& c : mine) {
    if (o.progress) progress_bar(done, static_cast<int>(mine.size()), c.id);
    const std::filesystem::path file = dir / (c.id + ".json");
    const json key = case_key(c, o);
    json record;
    if (std::filesystem::exists(file)) {
      try {
        json old = read_json_file(file);
        if (old.contains("key") && old["key"] == key && old.contains("result")) record = old;
      } catch (const InvalidInput&) {
        // A damaged file is recomputed.
      }
    }
    if (record.is_null()) {
      const CaseRun r = run_case(c, ctx);
      record = {{"schema_version", kVerifySchemaVersion}, {"key", key}, {"result", to_json(r)}};
      write_json_file(file, record);
    }
    files.push_back(std::move(record));
    ++done;
  }
  if (o.progress) progress_bar(done, static_cast<int>(mine.size()), "done");
  return summarize(files, o, run_label(o));
}

StudySummary merge_study(const std::vector<std::filesystem::path>& dirs, const StudyOptions& o) {
  std::vector<CaseSpec> cases = generate_cases(o.tier, o.seed);
  std::map<std::string, int> index;
  for (const CaseSpec& c : cases) index[c.id] = c.index;
  std::map<int, json> by_index;
  for (const std::filesystem::path& d : dirs) {
    if (!std::filesystem::is_directory(d))
      throw InvalidInput(fmt::format("--merge: {} is not a directory", d.string()));
    for (const auto& e : std::filesystem::recursive_directory_iterator(d)) {
      if (!e.is_regular_file() || e.path().extension() != ".json") continue;
      // Case files are written atomically (write_json_file), so one that does not parse is
      // damaged: name it rather than merge a study with a case silently missing.
      json j = read_json_file(e.path());
      if (!j.is_object() || !j.contains("key") || !j.contains("result")) continue;
      const json& k = j["key"];
      if (k.value("tier", "") != to_string(o.tier) || k.value("seed", std::uint64_t{0}) != o.seed ||
          k.value("mutation", "") != to_string(o.mutation))
        continue;
      auto it = index.find(k.value("case_id", ""));
      if (it == index.end()) continue;
      by_index[it->second] = std::move(j);
    }
  }
  if (by_index.empty())
    throw InvalidInput(
        fmt::format("--merge: no case file of tier {}, seed {}, mutation {} under {}",
                    to_string(o.tier), o.seed, to_string(o.mutation),
                    fmt::join(std::vector<std::string>(dirs.begin(), dirs.end()), ", ")));
  std::vector<json> files;
  for (auto& [i, j] : by_index) files.push_back(std::move(j));
  StudyOptions merged = o;
  merged.shard_index = 0;
  merged.shard_count = 1;
  return summarize(files, merged, run_label(o));
}

}  // namespace constellation::verify
