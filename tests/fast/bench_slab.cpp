// bench_slab: slab totals (UR1, UT1, URU, UTU) of nacre::fast::SolveSlab against Prahl's adding-doubling
// program `ad` (github.com/scottprahl/iad), side by side in one process (issue 20, "Speed"; the table and
// how to build the library: docs/benchmarks/fast.md, "Slab totals against Prahl's ad").
//
//   bench_slab [--ad-lib PATH] [--reps N] [--batch-ms MS]
//   bench_slab --profile CASE Q CALLS   (CALLS Nacre solves of case CASE (0-3) at quadrature Q, for perf)
//
// --ad-lib: a shared library built from ad's public source, loaded with dlopen; its ez_RT(n, n_slab,
// n_top_slide, n_bottom_slide, a, b, g, &UR1, &UT1, &URU, &UTU) is called (slides of index 1 are no
// slides; b = HUGE_VAL is the semi-infinite slab; normal incidence). Without it, Nacre alone.
//
// For each case and each tolerance: the reference is the run at the highest quadrature of each code
// (Nacre 256; ad 128, its maximum, or the last it solves: see AdSolves); the two are printed with their
// largest relative difference, and the one whose last two ladder steps differ less is the reference. A code's
// quadrature for a tolerance is the smallest of its ladder from which on every run is within the tolerance of
// the reference (largest relative error of the four totals, those above 1e-12). Then N repetitions,
// alternating the two codes, each a batch of solves lasting about MS ms (thread CPU time: on a shared machine
// it measures our work, not the queue); printed: the median ms per solve of each and their ratio ad / Nacre.
#include <dlfcn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "model/fast/slab.h"
#include "tests/bench_timing.h"

namespace {

using nacre::fast::SlabResult;
using nacre::fast::SlabSpec;

using EzRt = void (*)(int, double, double, double, double, double, double, double*, double*, double*,
                      double*);

struct Case {
  double albedo, depth, g, n;
};

constexpr double kInf = std::numeric_limits<double>::infinity();
// The four cases of issue 20.
const Case kCases[] = {{0.9, 1, 0.8, 1.0}, {0.95, 2, 0.7, 1.5}, {0.99, 10, 0.9, 1.5}, {0.8, kInf, 0, 1.4}};
constexpr double kTolerances[] = {1e-4, 1e-5};
constexpr int kNacreReference = 256;
constexpr int kAdReference = 128;  // ad's MAX_QUAD_PTS

volatile double g_sink = 0;  // keeps the timed solves from being optimised away

using Solver = std::function<SlabResult(const Case&, int)>;

SlabResult SolveNacre(const Case& c, int q) {
  SlabSpec s;
  s.albedo = c.albedo;
  s.optical_depth = c.depth;
  s.g = c.g;
  s.n = c.n;
  s.quadrature = q;
  auto r = nacre::fast::SolveSlab(s);
  if (!r.ok()) {
    std::fprintf(stderr, "SolveSlab: %s\n", r.status().message().c_str());
    std::exit(1);
  }
  return *r;
}

Solver AdSolver(EzRt ez_rt) {
  return [ez_rt](const Case& c, int q) {
    SlabResult r;
    ez_rt(q, c.n, 1.0, 1.0, c.albedo, c.depth, c.g, &r.ur1, &r.ut1, &r.uru, &r.utu);
    return r;
  };
}

// Largest relative difference of the totals of a from those of ref, over the totals of ref above 1e-12.
double MaxRelError(const SlabResult& a, const SlabResult& ref) {
  const double av[] = {a.ur1, a.ut1, a.uru, a.utu}, rv[] = {ref.ur1, ref.ut1, ref.uru, ref.utu};
  double e = 0;
  for (int k = 0; k < 4; ++k)
    if (std::abs(rv[k]) > 1e-12) e = std::max(e, std::abs(av[k] - rv[k]) / std::abs(rv[k]));
  return e;
}

std::vector<int> NacreLadder() {
  std::vector<int> q;
  for (int k = 2; k <= 32; k += 2) q.push_back(k);
  for (int k = 40; k <= 128; k += 8) q.push_back(k);
  for (int k : {160, 192, 224, kNacreReference}) q.push_back(k);
  return q;
}

std::vector<int> AdLadder() {
  std::vector<int> q;
  for (int k = 4; k <= kAdReference; k += 4) q.push_back(k);
  return q;
}

// One code's runs over its ladder for one case.
struct Runs {
  std::vector<int> q;
  std::vector<SlabResult> r;
  // The change between the last two runs, relative (how converged the last one is).
  double LastStep() const { return MaxRelError(r[r.size() - 2], r.back()); }
  // The smallest ladder quadrature from which on every run is within tol of ref (0: none).
  int QuadratureFor(double tol, const SlabResult& ref) const {
    int found = 0;
    for (int k = static_cast<int>(q.size()) - 1; k >= 0 && MaxRelError(r[k], ref) <= tol; --k) found = q[k];
    return found;
  }
};

Runs RunLadder(const Solver& solve, const Case& c, const std::vector<int>& ladder) {
  Runs runs;
  runs.q = ladder;
  for (int q : ladder) runs.r.push_back(solve(c, q));
  return runs;
}

// Whether ad solves case c at quadrature q, tried in a child process: ad exits the process where its Radau
// quadrature finds too few roots (this build: 64 points and more on a matched slab, 128 on a mismatched
// one).
bool AdSolves(const Solver& ad, const Case& c, int q) {
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid < 0) return false;
  if (pid == 0) {
    const int devnull = dup(2);
    if (devnull >= 0) close(2);  // ad's error message: the ladder stops there, said once below
    const SlabResult r = ad(c, q);
    _exit(std::isfinite(r.ur1) && r.ur1 >= 0 ? 0 : 1);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

// ad's ladder up to the last quadrature it solves this case at.
std::vector<int> AdLadderFor(const Solver& ad, const Case& c) {
  std::vector<int> usable;
  for (int q : AdLadder()) {
    if (!AdSolves(ad, c, q)) {
      std::printf("    ad stops at q = %d (its Radau quadrature finds too few roots)\n", q);
      break;
    }
    usable.push_back(q);
  }
  return usable;
}

double ThreadCpuMs() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

// Thread CPU ms per solve of one batch of `calls` solves.
double BatchMs(const Solver& solve, const Case& c, int q, long calls) {
  const double t0 = ThreadCpuMs();
  for (long i = 0; i < calls; ++i) g_sink = g_sink + solve(c, q).ur1;
  return (ThreadCpuMs() - t0) / static_cast<double>(calls);
}

// Solves per batch so that a batch lasts about batch_ms.
long CallsFor(const Solver& solve, const Case& c, int q, double batch_ms) {
  const double once = std::max(1e-4, BatchMs(solve, c, q, 3));
  return std::max(1L, static_cast<long>(batch_ms / once));
}

void PrintResult(const char* who, int q, const SlabResult& r) {
  std::printf("    %-5s q=%3d  UR1 %.9f  UT1 %.9f  URU %.9f  UTU %.9f\n", who, q, r.ur1, r.ut1, r.uru, r.utu);
}

struct Row {
  int case_index;
  double tol;
  int q_nacre, q_ad;
  double ms_nacre, ms_ad;
};

void PrintTable(const std::vector<Row>& rows, bool with_ad) {
  std::printf("\n| case (a, b, g, n) | tolerance | Nacre q | Nacre ms | ad q | ad ms | ad / Nacre |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const Row& w : rows) {
    const Case& c = kCases[w.case_index];
    char depth[16];
    std::snprintf(depth, sizeof depth, std::isinf(c.depth) ? "inf" : "%g", c.depth);
    std::printf("| %g, %s, %g, %g | %.0e | %d | %.4f |", c.albedo, depth, c.g, c.n, w.tol, w.q_nacre,
                w.ms_nacre);
    if (with_ad)
      std::printf(" %d | %.4f | %.2f |\n", w.q_ad, w.ms_ad, w.ms_ad / w.ms_nacre);
    else
      std::printf(" - | - | - |\n");
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string ad_path;
  int reps = 15;
  int profile_case = -1, profile_q = 0;
  long profile_calls = 0;
  double batch_ms = 20;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--ad-lib" && i + 1 < argc) {
      ad_path = argv[++i];
    } else if (a == "--reps" && i + 1 < argc) {
      reps = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--profile" && i + 3 < argc) {
      profile_case = std::clamp(std::atoi(argv[i + 1]), 0, static_cast<int>(std::size(kCases)) - 1);
      profile_q = std::atoi(argv[i + 2]);
      profile_calls = std::atol(argv[i + 3]);
      i += 3;
    } else if (a == "--batch-ms" && i + 1 < argc) {
      batch_ms = std::max(0.1, std::atof(argv[++i]));
    } else {
      std::fprintf(stderr,
                   "usage: bench_slab [--ad-lib PATH] [--reps N] [--batch-ms MS] | --profile CASE Q CALLS\n");
      return 2;
    }
  }
  if (profile_case >= 0) {
    const double ms = BatchMs(SolveNacre, kCases[profile_case], profile_q, profile_calls);
    std::printf("case %d, q = %d: %.4f ms per solve\n", profile_case, profile_q, ms);
    return 0;
  }
  Solver ad;
  if (!ad_path.empty()) {
    void* lib = dlopen(ad_path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
      std::fprintf(stderr, "dlopen %s: %s\n", ad_path.c_str(), dlerror());
      return 1;
    }
    auto ez_rt = reinterpret_cast<EzRt>(dlsym(lib, "ez_RT"));
    if (!ez_rt) {
      std::fprintf(stderr, "dlsym ez_RT: %s\n", dlerror());
      return 1;
    }
    ad = AdSolver(ez_rt);
  }
  const bool with_ad = static_cast<bool>(ad);
  const Solver nacre_solver = SolveNacre;
  std::vector<Row> rows;
  for (int ci = 0; ci < static_cast<int>(std::size(kCases)); ++ci) {
    const Case& c = kCases[ci];
    std::printf("case a=%g b=%g g=%g n=%g\n", c.albedo, c.depth, c.g, c.n);
    const Runs nr = RunLadder(nacre_solver, c, NacreLadder());
    PrintResult("Nacre", nr.q.back(), nr.r.back());
    std::printf("          last ladder step changes it by %.1e\n", nr.LastStep());
    SlabResult ref = nr.r.back();
    Runs ar;
    if (with_ad) {
      ar = RunLadder(ad, c, AdLadderFor(ad, c));
      PrintResult("ad", ar.q.back(), ar.r.back());
      std::printf("          last ladder step changes it by %.1e\n", ar.LastStep());
      std::printf("    the two differ by %.1e (relative, largest of the four); reference: %s\n",
                  MaxRelError(ar.r.back(), nr.r.back()), ar.LastStep() < nr.LastStep() ? "ad" : "Nacre");
      if (ar.LastStep() < nr.LastStep()) ref = ar.r.back();
    }
    for (double tol : kTolerances) {
      Row w{ci, tol, nr.QuadratureFor(tol, ref), with_ad ? ar.QuadratureFor(tol, ref) : 0, 0, 0};
      if (w.q_nacre == 0 || (with_ad && w.q_ad == 0)) {
        std::printf("    tolerance %.0e: not reached on a ladder (Nacre %d, ad %d)\n", tol, w.q_nacre,
                    w.q_ad);
        continue;
      }
      const long calls_n = CallsFor(nacre_solver, c, w.q_nacre, batch_ms);
      const long calls_a = with_ad ? CallsFor(ad, c, w.q_ad, batch_ms) : 0;
      std::vector<double> tn, ta;
      for (int r = 0; r < reps; ++r) {
        tn.push_back(BatchMs(nacre_solver, c, w.q_nacre, calls_n));
        if (with_ad) ta.push_back(BatchMs(ad, c, w.q_ad, calls_a));
      }
      w.ms_nacre = nacre::bench::Median(tn);
      if (with_ad) w.ms_ad = nacre::bench::Median(ta);
      std::printf("    tolerance %.0e: Nacre q=%d %.4f ms", tol, w.q_nacre, w.ms_nacre);
      if (with_ad) std::printf(", ad q=%d %.4f ms, ad / Nacre %.2f", w.q_ad, w.ms_ad, w.ms_ad / w.ms_nacre);
      std::printf("\n");
      rows.push_back(w);
    }
  }
  PrintTable(rows, with_ad);
  return 0;
}
