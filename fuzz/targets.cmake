# The fuzz targets (fuzz/README.md), one per reader of outside data and per numerical entry point;
# included by fuzz/CMakeLists.txt (the builds) and tests/CMakeLists.txt (the slow tier's short runs).
set(CONSTELLATION_FUZZ_TARGETS
  fuzz_network_json fuzz_nnet fuzz_query fuzz_mass_case fuzz_mass fuzz_bounds fuzz_censored)
