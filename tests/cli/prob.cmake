# `constellation prob`: reference cases of datasets/cdf-cases through the default estimator of
# each dimension (exact-1d, exact-2d, genz), an explicit estimator with --samples/--seed, the
# far tail in log space (P5b), --list, the empty region (probability 0, log_probability "-inf",
# status "empty"), and bad input (asymmetric or indefinite covariance, dimension mismatches,
# NaN, an estimator outside its domain, a semidefinite covariance refused by genz) with message
# and exit code 3. Bad cases are written at configure time into the build tree.
set(_cli $<TARGET_FILE:constellation>)
set(_cases ${PROJECT_SOURCE_DIR}/datasets/cdf-cases)
set(_dir ${CMAKE_CURRENT_BINARY_DIR}/prob_cases)
file(MAKE_DIRECTORY ${_dir})

cli_json_test(NAME cli:prob:list ARGS prob --list
  CHECKS "command == prob" "estimators.0.name == exact-1d" "estimators.1.name == exact-2d"
         "estimators.2.name == mc" "estimators.3.name == genz" "estimators.4.name == tilting")

# P1 (d = 2): exact-2d by default, 0.0677300307008491 (Owen's T identity).
cli_json_test(NAME cli:prob:P1 ARGS prob ${_cases}/P1.json
  CHECKS "error_kind == rounding" "estimator == exact-2d" "path == owens-t" "status == ok"
         "probability >= 0.067730030700848" "probability <= 0.067730030700850")

# P5b: 5.804246104641045e-47, log −106.4629096...; the log-space path.
cli_json_test(NAME cli:prob:P5b ARGS prob ${_cases}/P5b.json
  CHECKS "path == log-quadrature" "log_probability <= -106.46290963" "log_probability > -106.46290964"
         "probability >= 5.80424610464e-47" "probability < 5.80424610465e-47")

# B1 (d = 3): genz by default; 0.8279848975 to the 3σ error of 20000 points (≈ 1e-4).
cli_json_test(NAME cli:prob:B1 ARGS prob ${_cases}/B1.json --seed 7
  CHECKS "error_kind == three-sigma" "estimator == genz" "seed == 7" "status == ok"
         "probability >= 0.827" "probability < 0.830")

# Reliability: B1 keeps genz's bar ("ok", no fallback). P8_d12 (d = 12, m = 23, exact 1/(2^12 12!)
# = 5.0969e-13), where genz's lattice cannot hold its bar at default settings: the default says
# so and falls back to tilting (within 1 % of the exact value); asked for genz, the estimate is
# "unreliable" with a reason.
cli_json_test(NAME cli:prob:reliability_ok ARGS prob ${_cases}/B1.json
  CHECKS "reliability == ok" "fallback_from absent" "estimator == genz")
cli_json_test(NAME cli:prob:reliability_fallback ARGS prob ${_cases}/P8_d12.json
  CHECKS "reliability == ok" "estimator == tilting" "fallback_from == genz"
         "fallback_from_estimate.reliability == unreliable"
         "probability >= 5.046e-13" "probability <= 5.148e-13")
cli_json_test(NAME cli:prob:reliability_genz ARGS prob ${_cases}/P8_d12.json --estimator genz
  CHECKS "reliability == unreliable" "estimator == genz")

# mc with explicit --samples and --seed: the sample count is echoed.
cli_json_test(NAME cli:prob:mc ARGS prob ${_cases}/P4.json --estimator mc --samples 5000 --seed 3
  CHECKS "error_kind == standard-error" "estimator == mc" "samples == 5000" "seed == 3"
         "probability >= 0.50" "probability < 0.52")

# d = 1: exact-1d by default; P(−1 ≤ x ≤ 2) with x ~ N(0.5, 4) = Φ(0.75) − Φ(−0.75).
file(WRITE ${_dir}/one_d.json [=[{"mean": [0.5], "covariance": [[4]], "lower": [-1], "upper": [2]}]=])
cli_json_test(NAME cli:prob:one_d ARGS prob ${_dir}/one_d.json
  CHECKS "estimator == exact-1d" "probability >= 0.546745295246" "probability < 0.546745295247")

# Empty polytope: x ≤ −1 and x ≥ 1.
file(WRITE ${_dir}/empty.json [=[{"mean": [0, 0], "covariance": [[1, 0], [0, 1]], "A": [[1, 0], [-1, 0]], "b": [-1, -1]}]=])
cli_json_test(NAME cli:prob:empty ARGS prob ${_dir}/empty.json EXIT 0
  CHECKS "log_probability == -inf" "probability <= 0" "probability >= 0" "status == empty")

# Bad input: message on stderr and exit code 3.
# A function, not a macro: macro arguments are re-parsed, which would turn the regex escapes
# \\( and \\[ into bare groups and classes. Extra arguments are joined with spaces for sh.
function(_prob_bad name json regex)
  file(WRITE ${_dir}/${name}.json "${json}")
  string(REPLACE ";" " " extra "${ARGN}")
  add_test(NAME cli:prob:bad_${name}
           COMMAND sh -c "\"$0\" prob \"$1\" ${extra} 2>&1; echo \"exit=$?\"" ${_cli} ${_dir}/${name}.json)
  set_tests_properties(cli:prob:bad_${name} PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "${regex}.*exit=3")
endfunction()
_prob_bad(asymmetric [=[{"mean": [0, 0], "covariance": [[1, 0.5], [0.2, 1]], "lower": [0, 0], "upper": [1, 1]}]=]
          "error: .*asymmetric.json: covariance is not symmetric at \\(0, 1\\)")
_prob_bad(indefinite [=[{"mean": [0, 0], "covariance": [[1, 2], [2, 1]], "lower": [0, 0], "upper": [1, 1]}]=]
          "error: .*indefinite.json: covariance is not positive semidefinite")
_prob_bad(mean_size [=[{"mean": [0, 0, 0], "covariance": [[1, 0], [0, 1]], "lower": [0, 0], "upper": [1, 1]}]=]
          "error: .*mean_size.json: mean has size 3 but covariance is 2x2")
_prob_bad(A_columns [=[{"mean": [0, 0], "covariance": [[1, 0], [0, 1]], "A": [[1, 0, 0]], "b": [1]}]=]
          "error: .*A_columns.json: A has 3 columns but mean has size 2")
_prob_bad(b_size [=[{"mean": [0, 0], "covariance": [[1, 0], [0, 1]], "A": [[1, 0]], "b": [1, 2]}]=]
          "error: .*b_size.json: b has 2 entries but A has 1 rows")
_prob_bad(box_size [=[{"mean": [0, 0], "covariance": [[1, 0], [0, 1]], "upper": [1, 2, 3]}]=]
          "error: .*box_size.json: upper has 3 entries but mean has size 2")
_prob_bad(nan [=[{"mean": [0, "nan"], "covariance": [[1, 0], [0, 1]], "upper": [1, 2]}]=]
          "error: .*nan.json: mean\\[1\\]: expected a number")
_prob_bad(nan_limit [=[{"mean": [0, 0], "covariance": [[1, 0], [0, 1]], "upper": [1, "nan"]}]=]
          "error: .*nan_limit.json: upper\\[1\\]: value is NaN")
_prob_bad(domain [=[{"mean": [0, 0, 0], "covariance": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "upper": [1, 2, 3]}]=]
          "error: exact-2d needs d = 2, the case has d = 3" --estimator exact-2d)
_prob_bad(semidefinite [=[{"mean": [0, 0], "covariance": [[1, 1], [1, 1]], "upper": [1, 2]}]=]
          "error: genz needs a positive definite covariance; this one is only semidefinite \\(rank 1 < d = 2\\)" --estimator genz)
_prob_bad(unknown [=[{"mean": [0], "covariance": [[1]], "upper": [1]}]=]
          "error: unknown estimator 'tilt2' \\(known: exact-1d, exact-2d, mc, genz" --estimator tilt2)
_prob_bad(missing [=[{"mean": [0], "upper": [1]}]=]
          "error: .*missing.json: missing field 'covariance'")

# A semidefinite covariance goes to mc by default: x₀ = x₁, P(x₀ ≤ 1, x₁ ≤ 2) = Φ(1).
file(WRITE ${_dir}/semidefinite_ok.json [=[{"mean": [0, 0], "covariance": [[1, 1], [1, 1]], "upper": [1, 2]}]=])
cli_json_test(NAME cli:prob:semidefinite ARGS prob ${_dir}/semidefinite_ok.json --samples 4000
  CHECKS "estimator == mc" "probability >= 0.81" "probability < 0.87")

add_test(NAME cli:prob:no_case COMMAND sh -c "\"$0\" prob 2>&1; echo \"exit=$?\"" ${_cli})
set_tests_properties(cli:prob:no_case PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "error: prob: a CASE.json argument is required \\(or --list\\).*exit=2")
