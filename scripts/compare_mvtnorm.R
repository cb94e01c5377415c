#!/usr/bin/env Rscript
# R side of scripts/compare_estimators: mvtnorm::pmvnorm (GenzBretz) on polytopes {A x <= b}
# through the singular formulation y = A x ~ N(A mu, A Sigma A'), lower = -Inf, upper = b - A mu
# (datasets/cdf-cases/README.md: mvtnorm integrates over m - 1 dimensions this way).
#
# Usage: compare_mvtnorm.R MANIFEST.csv OUT.csv
#   MANIFEST.csv columns: name, m, abseps, repeats, file. Each file holds the lower limits
#   (m numbers, -Inf allowed), the upper limits (m numbers), then the m x m covariance, row by
#   row, whitespace separated.
# Writes OUT.csv: name, probability, error, msg, cpu_seconds, elapsed_seconds, repeats (times
# per call, mean over `repeats` calls, at least the manifest's and at least 0.25 s of CPU in all
# since system.time() ticks in milliseconds; cpu = user + system, robust to a loaded machine).
args <- commandArgs(trailingOnly = TRUE)
if (length(args) != 2) stop("usage: compare_mvtnorm.R MANIFEST.csv OUT.csv")
if (!requireNamespace("mvtnorm", quietly = TRUE)) {
  message("compare_mvtnorm.R: R package mvtnorm is not installed (Debian: r-cran-mvtnorm)")
  quit(status = 77)
}
suppressMessages(library(mvtnorm))
manifest <- read.csv(args[1], stringsAsFactors = FALSE)
out <- data.frame()
for (k in seq_len(nrow(manifest))) {
  row <- manifest[k, ]
  m <- row$m
  v <- scan(row$file, quiet = TRUE)
  stopifnot(length(v) == 2 * m + m * m)
  lower <- v[1:m]
  upper <- v[(m + 1):(2 * m)]
  sigma <- matrix(v[(2 * m + 1):length(v)], m, m, byrow = TRUE)
  alg <- GenzBretz(maxpts = 1e8, abseps = row$abseps, releps = 0)
  set.seed(1)
  # system.time() ticks in milliseconds and one call can take less: time batches of calls
  # (at least `repeats` calls and at least min_batch_seconds of CPU in all), per call = total / n.
  min_batch_seconds <- 0.25
  cpu <- 0
  elapsed <- 0
  n <- 0
  while (n < row$repeats || cpu < min_batch_seconds) {
    t <- system.time(p <- pmvnorm(lower = lower, upper = upper, sigma = sigma, algorithm = alg))
    cpu <- cpu + t[["user.self"]] + t[["sys.self"]]
    elapsed <- elapsed + t[["elapsed"]]
    n <- n + 1
  }
  out <- rbind(out, data.frame(name = row$name, probability = as.numeric(p),
                               error = attr(p, "error"), msg = attr(p, "msg"),
                               cpu_seconds = cpu / n, elapsed_seconds = elapsed / n,
                               repeats = n))
}
write.csv(out, args[2], row.names = FALSE)
