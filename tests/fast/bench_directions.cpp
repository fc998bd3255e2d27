// Many directions at linear cost (a program printing a table; not run by CTest). See
// docs/benchmarks/fast.md, "Many directions".
//   bench_directions [--paint P.json] [--max-n N] [--reference-directions K] [--reference-quadrature Q]
//                    [--exact-up-to N] [--sweep N]
// For N = 10, 100, ... up to --max-n random directions (incidence and viewing uniform over the hemisphere,
// a fixed seed), each in a child process of its own so that its peak memory is its own: a new model, one
// EvalBatch of the N queries (cold: the solve included), then the same batch again (warm), on one thread.
// Rows "nodes" solve the batch at its own directions (polar_nodes = 0, the only way before), up to
// --exact-up-to directions; rows "polar" the remainder on polar nodes (at every N, also below the default
// max_exact_polar_angles). The error is the
// largest over the first K directions and 41 wavelengths of |f - f_ref| / max(f_ref, 1e-3 max f_ref),
// against a reference with Q + Q nodes and a Fourier tolerance of 1e-7 evaluated one direction at a time.
// Then (unless --sweep 0) the same for --sweep directions (1000) as the number of polar nodes varies.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "base/geometry.h"
#include "model/fast/fast_model.h"
#include "model/paint/paint.h"

namespace {

using nacre::fast::FastModel;
using nacre::fast::FastModelOptions;
using Query = nacre::SpectralBrdf::Query;
using Clock = std::chrono::steady_clock;

double CpuMs() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

std::vector<Query> RandomQueries(size_t n) {
  std::mt19937_64 rng(20261220);
  std::uniform_real_distribution<double> u(0, 1);
  auto direction = [&] {
    const double mu = u(rng), phi = 2 * nacre::kPi * u(rng);
    const double s = std::sqrt(std::max(0.0, 1 - mu * mu));
    return nacre::Vector3(s * std::cos(phi), s * std::sin(phi), std::max(mu, 1e-6));
  };
  std::vector<Query> q(n);
  for (auto& x : q) {
    x.wi = direction();
    x.wo = direction();
  }
  return q;
}

struct Row {
  double cold_ms = 0, warm_ms = 0, peak_mb = 0, error = -1;
  int orders = 0;
};

// The reference values of the first k queries (one at a time: 2 user nodes per solve).
std::vector<double> Reference(const nacre::Paint& paint, const std::vector<Query>& q, size_t k,
                              int quadrature) {
  FastModelOptions o;
  o.SetQuadrature(quadrature);
  o.fourier_tolerance = 1e-7;
  o.threads = 0;
  auto model = FastModel::Create(paint, o).value();
  const size_t nw = o.wavelengths.size();
  std::vector<double> f(k * nw);
  for (size_t i = 0; i < k; ++i)
    model->EvalBatch(std::span<const Query>(&q[i], 1), std::span<double>(&f[i * nw], nw), {});
  return f;
}

Row Measure(const nacre::Paint& paint, size_t n, int polar_nodes, const std::vector<double>& ref, size_t k) {
  FastModelOptions o;
  o.polar_nodes = polar_nodes;
  o.max_exact_polar_angles = 2;  // the polar rows take the polar nodes at every N
  const std::vector<Query> q = RandomQueries(n);
  const size_t nw = o.wavelengths.size();
  std::vector<double> f(n * nw);
  Row row;
  const double t0 = CpuMs();
  auto model = FastModel::Create(paint, o).value();
  model->EvalBatch(q, f, {});
  const double t1 = CpuMs();
  model->EvalBatch(q, f, {});
  const double t2 = CpuMs();
  row.cold_ms = t1 - t0;
  row.warm_ms = t2 - t1;
  row.orders = model->last_fourier_orders();
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  row.peak_mb = static_cast<double>(ru.ru_maxrss) / 1024;
  if (!ref.empty()) {
    const size_t kk = std::min(k, n);
    double fmax = 0;
    for (size_t i = 0; i < kk * nw; ++i) fmax = std::max(fmax, ref[i]);
    row.error = 0;
    for (size_t i = 0; i < kk * nw; ++i)
      row.error = std::max(row.error, std::abs(f[i] - ref[i]) / std::max(ref[i], 1e-3 * fmax));
  }
  return row;
}

// Runs Measure in a child process (its own peak memory) and returns its row.
Row InChild(const nacre::Paint& paint, size_t n, int polar_nodes, const std::vector<double>& ref, size_t k) {
  int fd[2];
  if (pipe(fd) != 0) std::abort();
  const pid_t pid = fork();
  if (pid == 0) {
    close(fd[0]);
    const Row r = Measure(paint, n, polar_nodes, ref, k);
    if (write(fd[1], &r, sizeof r) != static_cast<ssize_t>(sizeof r)) _exit(1);
    _exit(0);
  }
  close(fd[1]);
  Row r;
  if (read(fd[0], &r, sizeof r) != static_cast<ssize_t>(sizeof r)) r.error = -2;
  close(fd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string paint_file = std::string(NACRE_DATA_DIR) + "/paints/ershov_pearl_over_blue.json";
  size_t max_n = 100000, k = 40, exact_up_to = 100, sweep_n = 1000;
  int ref_q = 32;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--paint")
      paint_file = argv[i + 1];
    else if (a == "--max-n")
      max_n = std::strtoul(argv[i + 1], nullptr, 10);
    else if (a == "--reference-directions")
      k = std::strtoul(argv[i + 1], nullptr, 10);
    else if (a == "--reference-quadrature")
      ref_q = std::atoi(argv[i + 1]);
    else if (a == "--exact-up-to")
      exact_up_to = std::strtoul(argv[i + 1], nullptr, 10);
    else if (a == "--sweep")
      sweep_n = std::strtoul(argv[i + 1], nullptr, 10);
    else {
      std::fprintf(stderr, "bench_directions: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  auto paint = nacre::LoadPaint(paint_file);
  if (!paint.ok()) {
    std::fprintf(stderr, "%s\n", paint.status().message().c_str());
    return 2;
  }
  const std::vector<double> ref =
      k > 0 ? Reference(*paint, RandomQueries(k), k, ref_q) : std::vector<double>();
  std::printf(
      "paint %s; reference %d + %d nodes, tolerance 1e-7, first %zu directions; one thread, CPU time\n\n",
      paint_file.c_str(), ref_q, ref_q, k);
  std::printf(
      "| directions | solved at | cold (ms) | warm (ms) | peak memory (MB) | Fourier orders | max rel. error "
      "|\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (size_t n = 10; n <= max_n; n *= 10)
    for (bool polar : {false, true}) {
      if (!polar && n > exact_up_to) continue;
      const Row r = InChild(*paint, n, polar ? FastModelOptions().polar_nodes : 0, ref, k);
      std::printf("| %zu | %s | %.1f | %.1f | %.0f | %d | %.2e |\n", n,
                  polar ? "polar nodes" : "its directions", r.cold_ms, r.warm_ms, r.peak_mb, r.orders,
                  r.error);
      std::fflush(stdout);
    }
  if (sweep_n == 0) return 0;
  std::printf("\n%zu directions, the number of polar nodes varied:\n\n", sweep_n);
  std::printf(
      "| polar nodes | cold (ms) | warm (ms) | Fourier orders | max rel. error |\n|---|---|---|---|---|\n");
  for (int m : {8, 12, 16, 20, 24}) {
    const Row r = InChild(*paint, sweep_n, m, ref, k);
    std::printf("| %d | %.1f | %.1f | %d | %.2e |\n", m, r.cold_ms, r.warm_ms, r.orders, r.error);
    std::fflush(stdout);
  }
}
