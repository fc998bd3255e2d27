// Benchmarks of the fast model (a program printing tables; not run by CTest). See docs/benchmarks/fast.md.
//   bench_fast [--quick] [--csv PATH]
//   bench_fast --orders-of-scattering   (section 3f alone)
//   bench_fast --correlation-cost [--reps N]   (what the correlated paths cost: every example paint's cold
//       and warm ASTM time on one thread with FastModelOptions::correlated_paths on and off, runs
//       alternated, medians and their ratio)
//   bench_fast --paint P.json [--reps N] [--quadrature Q] [--table T] [--threads K]   (only section 1's cold
//       time for one paint, for profiling: N cold evaluations, median and minimum printed; Q + Q nodes if
//       given; with T, a T x T x 2T table instead of the ASTM geometries; on K threads, wall time, else
//       CPU time on one)
// 1. The 6 ASTM E2194 geometries, 41 wavelengths, for every data/paints/*.json: cold (new model, first
//    call) and warm (repeat), 1 thread and all threads; medians of repeated runs.
// 2. A full table (BuildTable).
// 3. Time vs error against a converged run as the quadrature, the Fourier tolerance and the initial
//    sublayer change (written to --csv for docs/img/fast_time_error.png).
//    3b/3c/3d: the grid's lobes widened vs real on coarse grids, the nodes narrow lobes need, and escape vs
//    trapped nodes. 3e: two ways of solving less (fewer wavelengths, coarser high orders) and their errors.
//    3f: the remainder split into light scattered twice and more, and the coarse grids' error in each.
// 4. Scaling with the number of layers.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "base/geometry.h"
#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "tests/bench_timing.h"

namespace {

using nacre::fast::FastModel;
using nacre::fast::FastModelOptions;
using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
// CPU time of the process in ms: on a shared, loaded machine it measures our work, not the queue.
double CpuMs() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}
using nacre::bench::Median;

std::vector<nacre::SpectralBrdf::Query> Astm() {
  std::vector<nacre::SpectralBrdf::Query> q;
  for (const auto& g : nacre::AstmE2194Geometries())
    q.push_back({nacre::DirectionFromDeg(g.geometry.in), nacre::DirectionFromDeg(g.geometry.out)});
  return q;
}

struct Timing {
  double cold_ms, warm_ms;
  int orders;
};

Timing TimeAstm(const nacre::Paint& paint, const FastModelOptions& o, int reps) {
  const auto q = Astm();
  std::vector<double> cold, warm;
  int orders = 0;
  for (int r = 0; r < reps; ++r) {
    auto m = FastModel::Create(paint, o);
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", m.status().message().c_str());
      std::exit(1);
    }
    std::vector<double> f(q.size() * o.wavelengths.size());
    const bool cpu = o.threads == 1;
    const auto t0 = Clock::now();
    const double c0 = CpuMs();
    (*m)->EvalBatch(q, f, {});
    const auto t1 = Clock::now();
    const double c1 = CpuMs();
    (*m)->EvalBatch(q, f, {});
    const auto t2 = Clock::now();
    const double c2 = CpuMs();
    cold.push_back(cpu ? c1 - c0 : Ms(t0, t1));
    warm.push_back(cpu ? c2 - c1 : Ms(t1, t2));
    orders = (*m)->last_fourier_orders();
  }
  return {Median(cold), Median(warm), orders};
}

std::vector<double> EvalAstm(const nacre::Paint& paint, const FastModelOptions& o, double* ms) {
  auto m = FastModel::Create(paint, o);
  const auto q = Astm();
  std::vector<double> f(q.size() * o.wavelengths.size());
  const auto t0 = Clock::now();
  const double c0 = CpuMs();
  (*m)->EvalBatch(q, f, {});
  *ms = o.threads == 1 ? CpuMs() - c0 : Ms(t0, Clock::now());
  return f;
}

// One cold BuildTable(nt, np) on a new model: CPU ms on one thread, wall ms on more (as EvalAstm).
double TimeTable(const nacre::Paint& paint, const FastModelOptions& o, int nt, int np, size_t* entries,
                 int* orders) {
  auto m = FastModel::Create(paint, o);
  const auto t0 = Clock::now();
  const double c0 = CpuMs();
  const size_t n = (*m)->BuildTable(nt, np).f.size();
  const double ms = o.threads == 1 ? CpuMs() - c0 : Ms(t0, Clock::now());
  if (entries) *entries = n;
  if (orders) *orders = (*m)->last_fourier_orders();
  return ms;
}

// The exact single scattering and the grid's remainder at the 6 ASTM geometries ([q * nw + l] each).
void EvalAstmParts(const nacre::Paint& paint, const FastModelOptions& o, std::vector<double>* single,
                   std::vector<double>* rest) {
  auto m = FastModel::Create(paint, o);
  const auto q = Astm();
  single->assign(q.size() * o.wavelengths.size(), 0);
  rest->assign(single->size(), 0);
  (*m)->EvalParts(q, *single, *rest);
}

double MaxRelError(const std::vector<double>& a, const std::vector<double>& ref) {
  double e = 0, fmax = 0;
  for (double v : ref) fmax = std::max(fmax, std::abs(v));
  for (size_t i = 0; i < a.size(); ++i)
    e = std::max(e, std::abs(a[i] - ref[i]) / std::max(std::abs(ref[i]), 1e-3 * fmax));
  return e;
}

// 3f. Light scattered twice against the rest of the remainder, and where a coarse grid's error sits.
// Every kernel scaled by s (FastModelOptions::scattering_scale, extinction kept): remainder(s) = s^2 f2 +
// s^3 f3 + ..., f2 by Richardson from s = 0.01 and 0.02. All runs at Fourier tolerance 1e-9 (the series'
// tolerance is relative to its largest term, the single scattering, O(s)), 512 azimuth samples.
void SectionScatteringOrders(const nacre::Paint& paint, const std::string& pearl, int hw) {
  struct Parts {
    std::vector<double> f, single, twice, more;
  };
  auto parts = [&](int nodes) {
    auto run = [&](double scale, std::vector<double>* single, std::vector<double>* rest) {
      FastModelOptions o;
      o.SetQuadrature(nodes);
      o.refine_for_narrow_lobes = false;
      o.fourier_tolerance = 1e-9;
      o.azimuth_samples = 512;
      o.max_fourier_orders = 200;
      o.scattering_scale = scale;
      o.threads = hw;
      EvalAstmParts(paint, o, single, rest);
    };
    const double sc = 0.01;
    std::vector<double> s1, r1, sa, ra, sb, rb;
    run(1, &s1, &r1);
    run(sc, &sa, &ra);
    run(2 * sc, &sb, &rb);
    Parts p;
    for (size_t i = 0; i < s1.size(); ++i) {
      p.f.push_back(s1[i] + r1[i]);
      p.single.push_back(s1[i]);
      p.twice.push_back(2 * ra[i] / (sc * sc) - rb[i] / (4 * sc * sc));
      p.more.push_back(r1[i] - p.twice.back());
    }
    return p;
  };
  const Parts fine = parts(24);
  std::printf("\n## 3f. Scattered once, twice, more (%s, 6 ASTM geometries; 24 + 24 nodes)\n\n",
              std::filesystem::path(pearl).filename().c_str());
  std::printf("| aspecular angle | single | twice | three or more times |\n|---|---|---|---|\n");
  const char* aspec[] = {"-15", "15", "25", "45", "75", "110"};
  const FastModelOptions defaults;
  const std::vector<double>& nm = defaults.wavelengths.nm();
  const size_t nw = nm.size();
  size_t l550 = 0;
  for (size_t l = 0; l < nw; ++l)
    if (std::abs(nm[l] - 550) < std::abs(nm[l550] - 550)) l550 = l;
  for (size_t g = 0; g < 6; ++g) {
    const size_t i = g * nw + l550;
    std::printf("| %s° | %.3f | %.3f | %.3f |\n", aspec[g], fine.single[i] / fine.f[i],
                fine.twice[i] / fine.f[i], fine.more[i] / fine.f[i]);
  }
  std::printf(
      "\n(shares of f at %.0f nm)\n\n| nodes | max error of f | of its twice-scattered part | of the rest "
      "|\n|---|---|---|---|\n",
      nm[l550]);
  double fmax = 0;
  for (double v : fine.f) fmax = std::max(fmax, v);
  for (int n : {3, 4, 6, 8}) {
    const Parts c = parts(n);
    double ef = 0, et = 0, em = 0;
    for (size_t i = 0; i < c.f.size(); ++i) {
      const double den = std::max(fine.f[i], 1e-3 * fmax);
      ef = std::max(ef, std::abs(c.f[i] - fine.f[i]) / den);
      et = std::max(et, std::abs(c.twice[i] - fine.twice[i]) / den);
      em = std::max(em, std::abs(c.more[i] - fine.more[i]) / den);
    }
    std::printf("| %d + %d | %.2e | %.2e | %.2e |\n", n, n, ef, et, em);
  }
}

}  // namespace

// data/paints/*.json, sorted.
std::vector<std::filesystem::path> ExamplePaints() {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(std::string(NACRE_DATA_DIR) + "/paints"))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

// The correlated paths' cost (--correlation-cost): one-thread CPU times with the correction on and off,
// each repetition running both (alternated, so that the machine's load falls on both alike).
void SectionCorrelationCost(int reps) {
  const std::vector<std::filesystem::path> files = ExamplePaints();
  std::printf(
      "## Correlated paths: cost, 6 ASTM geometries, 41 wavelengths, 1 thread (CPU ms, median of %d)\n\n",
      reps);
  std::printf("| paint | cold, on | cold, off | cold on / off | warm, on | warm, off | warm on / off |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const auto& path : files) {
    auto paint = nacre::LoadPaint(path.string());
    if (!paint.ok()) continue;
    std::vector<double> cold[2], warm[2];
    for (int r = 0; r < reps; ++r)
      for (int on = 0; on < 2; ++on) {
        FastModelOptions o;
        o.threads = 1;
        o.correlated_paths = on == 1;
        const Timing t = TimeAstm(*paint, o, 1);
        cold[on].push_back(t.cold_ms);
        warm[on].push_back(t.warm_ms);
      }
    const double c1 = Median(cold[1]), c0 = Median(cold[0]), w1 = Median(warm[1]), w0 = Median(warm[0]);
    std::printf("| %s | %.2f | %.2f | %.3f | %.4f | %.4f | %.2f |\n", path.filename().c_str(), c1, c0,
                c1 / c0, w1, w0, w1 / w0);
  }
}

int main(int argc, char** argv) {
  bool quick = false;
  std::string csv_path, only_paint;
  int only_reps = 20, only_quadrature = 0, only_table = 0, only_threads = 1;
  bool only_orders = false, correlation_cost = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") quick = true;
    if (a == "--csv" && i + 1 < argc) csv_path = argv[++i];
    if (a == "--paint" && i + 1 < argc) only_paint = argv[++i];
    if (a == "--reps" && i + 1 < argc) only_reps = std::max(1, std::atoi(argv[++i]));
    if (a == "--quadrature" && i + 1 < argc) only_quadrature = std::atoi(argv[++i]);
    if (a == "--table" && i + 1 < argc) only_table = std::atoi(argv[++i]);
    if (a == "--threads" && i + 1 < argc) only_threads = std::max(1, std::atoi(argv[++i]));
    if (a == "--orders-of-scattering") only_orders = true;
    if (a == "--correlation-cost") correlation_cost = true;
  }
  if (only_orders) {  // section 3f alone
    const std::string file = std::string(NACRE_DATA_DIR) + "/paints/ershov_pearl_over_blue.json";
    SectionScatteringOrders(*nacre::LoadPaint(file), file,
                            static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
    return 0;
  }
  if (correlation_cost) {
    SectionCorrelationCost(only_reps);
    return 0;
  }
  if (!only_paint.empty()) {
    auto paint = nacre::LoadPaint(only_paint);
    if (!paint.ok()) {
      std::fprintf(stderr, "%s\n", paint.status().message().c_str());
      return 1;
    }
    FastModelOptions o;
    o.threads = only_threads;
    if (only_quadrature > 0) o.SetQuadrature(only_quadrature);
    std::vector<double> times;
    for (int r = 0; r < only_reps; ++r) {
      double ms = 0;
      if (only_table > 0) {
        int orders = 0;
        ms = TimeTable(*paint, o, only_table, 2 * only_table, nullptr, &orders);
        if (r == 0) std::printf("Fourier orders: %d\n", orders);
      } else {
        EvalAstm(*paint, o, &ms);
      }
      times.push_back(ms);
    }
    std::printf("%s: %s, 41 wavelengths, %d thread(s), cold: median %.2f ms, min %.2f ms %s (%d runs)\n",
                only_paint.c_str(),
                only_table > 0 ? ("table " + std::to_string(only_table) + " x " + std::to_string(only_table) +
                                  " x " + std::to_string(2 * only_table))
                                     .c_str()
                               : "6 ASTM geometries",
                only_threads, Median(times), *std::min_element(times.begin(), times.end()),
                only_threads == 1 ? "CPU" : "wall", only_reps);
    return 0;
  }
  const int reps = quick ? 3 : 7;
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const std::string dir = std::string(NACRE_DATA_DIR) + "/paints";
  const std::vector<std::filesystem::path> files = ExamplePaints();

  std::printf("## 1. ASTM E2194 6 geometries, 41 wavelengths, default options (median of %d)\n\n", reps);
  std::printf(
      "| paint | layers | cold 1 thread (CPU ms) | warm 1 thread (CPU ms) | cold %d threads (wall ms) | warm "
      "%d threads (wall ms) | Fourier orders |\n",
      hw, hw);
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const auto& path : files) {
    auto paint = nacre::LoadPaint(path.string());
    if (!paint.ok()) {
      std::printf("| %s | load failed: %s |\n", path.filename().c_str(), paint.status().message().c_str());
      continue;
    }
    FastModelOptions o;
    o.threads = 1;
    const Timing t1 = TimeAstm(*paint, o, reps);
    o.threads = hw;
    const Timing tn = TimeAstm(*paint, o, reps);
    std::printf("| %s | %zu | %.2f | %.4f | %.2f | %.4f | %d |\n", path.filename().c_str(),
                paint->layers.size(), t1.cold_ms, t1.warm_ms, tn.cold_ms, tn.warm_ms, t1.orders);
  }

  // The two-layer pearl of the goals: Ershov's pearl over blue if present, else the first paint.
  std::string pearl = dir + "/ershov_pearl_over_blue.json";
  if (!std::filesystem::exists(pearl)) pearl = files.front().string();
  const nacre::Paint paint = *nacre::LoadPaint(pearl);

  std::printf("\n## 2. Full table (BuildTable), %s, 41 wavelengths, cold (median of %d)\n\n",
              std::filesystem::path(pearl).filename().c_str(), reps);
  std::printf(
      "| n_theta | n_phi | entries | 1 thread (CPU ms) | %d threads (wall ms) | Fourier orders "
      "|\n|---|---|---|---|---|---|\n",
      hw);
  for (auto [nt, np] : std::vector<std::pair<int, int>>{{8, 16}, {16, 32}}) {
    double per_threads[2];
    size_t entries = 0;
    int orders = 0;
    for (int k = 0; k < 2; ++k) {
      FastModelOptions o;
      o.threads = k == 0 ? 1 : hw;
      std::vector<double> times;
      for (int r = 0; r < reps; ++r) times.push_back(TimeTable(paint, o, nt, np, &entries, &orders));
      per_threads[k] = Median(times);
    }
    std::printf("| %d | %d | %zu | %.1f | %.1f | %d |\n", nt, np, entries, per_threads[0], per_threads[1],
                orders);
  }

  std::printf("\n## 3. Time vs error, %s, 6 ASTM geometries, 41 wavelengths, 1 thread, cold\n\n",
              std::filesystem::path(pearl).filename().c_str());
  FastModelOptions ref_o;
  ref_o.threads = hw;
  ref_o.escape_nodes = quick ? 24 : 32;
  ref_o.trapped_nodes = ref_o.escape_nodes;
  ref_o.fourier_tolerance = 1e-7;
  ref_o.max_fourier_orders = 256;
  ref_o.azimuth_samples = 1024;
  ref_o.sublayer_optical_depth = 1.0 / 8192;
  double ref_ms = 0;
  const std::vector<double> ref = EvalAstm(paint, ref_o, &ref_ms);
  std::printf(
      "reference: %d escape nodes, %d trapped, tolerance 1e-7, sublayer tau 1/8192, 1024 azimuth samples "
      "(%.0f ms on %d threads)\n\n",
      ref_o.escape_nodes, ref_o.trapped_nodes, ref_ms, hw);
  std::printf(
      "| varied | escape nodes | trapped | Fourier tol | sublayer tau | CPU time (ms) | max rel. error "
      "|\n|---|---|---|---|---|---|---|\n");
  std::FILE* csv = csv_path.empty() ? nullptr : std::fopen(csv_path.c_str(), "w");
  if (csv) std::fprintf(csv, "series,escape,trapped,tol,tau0,time_ms,error\n");
  auto row = [&](const char* what, FastModelOptions o) {
    o.threads = 1;
    std::vector<double> times;
    std::vector<double> f;
    for (int r = 0; r < (quick ? 1 : 3); ++r) {
      double ms = 0;
      f = EvalAstm(paint, o, &ms);
      times.push_back(ms);
    }
    const double ms = Median(times), err = MaxRelError(f, ref);
    std::printf("| %s | %d | %d | %.0e | 1/%.0f | %.2f | %.2e |\n", what, o.escape_nodes, o.trapped_nodes,
                o.fourier_tolerance, 1 / o.sublayer_optical_depth, ms, err);
    if (csv)
      std::fprintf(csv, "%s,%d,%d,%g,%g,%g,%g\n", what, o.escape_nodes, o.trapped_nodes, o.fourier_tolerance,
                   o.sublayer_optical_depth, ms, err);
  };
  for (int n : {4, 6, 8, 10, 12, 16}) {
    FastModelOptions o;
    o.SetQuadrature(n);
    o.refine_for_narrow_lobes = false;  // the series measures the grid itself
    row("quadrature", o);
  }
  for (double tol : {1e-2, 1e-3, 1e-4, 1e-5}) {
    FastModelOptions o;
    o.fourier_tolerance = tol;
    row("fourier", o);
  }
  for (double tau : {1.0 / 32, 1.0 / 128, 1.0 / 512, 1.0 / 2048}) {
    FastModelOptions o;
    o.sublayer_optical_depth = tau;
    row("sublayer", o);
  }
  // The same problem with every sublayer doubled (no exact-in-depth thick sublayers), for comparison.
  for (double tau : {1.0 / 512, 1.0 / 8192}) {
    FastModelOptions o;
    o.exact_thick_sublayers = false;
    o.sublayer_optical_depth = tau;
    row("doubling only", o);
  }
  // Widened against real lobes on coarse grids (the widening was the default until 2026-12-14).
  std::printf(
      "\n## 3b. Grid lobes widened to 60° / escape nodes vs the real lobes (n + n/2 nodes), same "
      "reference\n\n");
  std::printf(
      "| escape nodes | trapped | grid lobes | CPU time (ms) | max rel. error |\n|---|---|---|---|---|\n");
  for (int n : {6, 8, 10, 12}) {
    for (bool widen : {true, false}) {
      FastModelOptions o;
      o.escape_nodes = n;
      o.trapped_nodes = n / 2;  // the proportion of the former default (12 + 6)
      o.refine_for_narrow_lobes = false;
      o.grid_min_sigma_deg = widen ? 60.0 / n : 0;
      o.threads = 1;
      double ms = 0;
      const std::vector<double> f = EvalAstm(paint, o, &ms);
      std::printf("| %d | %d | %s | %.2f | %.2e |\n", n, n / 2, widen ? "widened" : "real", ms,
                  MaxRelError(f, ref));
    }
  }
  if (csv) std::fclose(csv);

  // Narrow lobes: how many escape nodes the grid needs to hold a lobe of spread sigma (real lobes), on the
  // silver metallic with its flakes' sigma set to 3°, 2° and 1.5°, against 40 nodes.
  const std::string metallic = dir + "/silver_metallic.json";
  if (std::filesystem::exists(metallic)) {
    std::printf(
        "\n## 3c. Narrow lobes: silver_metallic.json with sigma set, real lobes, 8 trapped nodes, 6 ASTM "
        "geometries, 1 thread, cold\n\n");
    std::printf(
        "reference: 40 escape nodes, 20 trapped, tolerance 1e-7, sublayer tau 1/8192, 1024 azimuth "
        "samples\n\n");
    std::printf("| sigma (deg) | escape nodes | CPU time (ms) | max rel. error |\n|---|---|---|---|\n");
    for (double sigma : {3.0, 2.0, 1.5}) {
      nacre::Paint m = *nacre::LoadPaint(metallic);
      for (auto& layer : m.layers)
        for (auto& f : layer.flakes) f.orientation_sigma_deg = sigma;
      FastModelOptions r = ref_o;
      r.escape_nodes = 40;
      r.trapped_nodes = 20;
      r.refine_for_narrow_lobes = false;
      double r_ms = 0;
      const std::vector<double> mref = EvalAstm(m, r, &r_ms);
      for (int n : {8, 10, 12, 16, 20}) {
        FastModelOptions o;
        o.escape_nodes = n;
        o.trapped_nodes = 8;
        o.refine_for_narrow_lobes = false;
        o.threads = 1;
        double ms = 0;
        const std::vector<double> f = EvalAstm(m, o, &ms);
        std::printf("| %.1f | %d | %.2f | %.2e |\n", sigma, n, ms, MaxRelError(f, mref));
      }
    }
  }

  // Where the nodes go: escape cone vs trapped segment, on the three pearls (each against its own
  // reference).
  std::printf(
      "\n## 3d. Escape vs trapped nodes, 6 ASTM geometries, 41 wavelengths, 1 thread, cold; reference %d + "
      "%d nodes as above\n\n",
      ref_o.escape_nodes, ref_o.trapped_nodes);
  std::printf("| paint | escape nodes | trapped | CPU time (ms) | max rel. error |\n|---|---|---|---|---|\n");
  for (const char* name : {"ershov_pearl_over_blue.json", "red_pearl_over_black.json", "white_pearl.json"}) {
    const std::string file = dir + "/" + name;
    if (!std::filesystem::exists(file)) continue;
    const nacre::Paint pp = *nacre::LoadPaint(file);
    double r_ms = 0;
    const std::vector<double> pref = EvalAstm(pp, ref_o, &r_ms);
    for (auto [e, t] : std::vector<std::pair<int, int>>{{4, 4}, {6, 6}, {8, 6}, {8, 8}, {12, 6}, {12, 12}}) {
      FastModelOptions o;
      o.escape_nodes = e;
      o.trapped_nodes = t;
      o.refine_for_narrow_lobes = false;  // the nodes as given
      o.threads = 1;
      std::vector<double> times, f;
      for (int r = 0; r < (quick ? 1 : 3); ++r) {
        double ms = 0;
        f = EvalAstm(pp, o, &ms);
        times.push_back(ms);
      }
      std::printf("| %s | %d | %d | %.2f | %.2e |\n", name, e, t, Median(times), MaxRelError(f, pref));
    }
  }

  // Two ways of solving less that were measured and rejected (docs/benchmarks/fast.md §3e).
  std::printf(
      "\n## 3e. Solving less: fewer wavelengths, coarser high orders (6 ASTM geometries, default "
      "options)\n\n");
  std::printf(
      "Remainder solved at every s-th wavelength only and interpolated linearly between (its error against "
      "the\n"
      "remainder solved at every wavelength, relative to the whole f):\n\n");
  std::printf("| paint | s = 2 | s = 4 |\n|---|---|---|\n");
  for (const char* name : {"ershov_pearl_over_blue.json", "red_pearl_over_black.json", "white_pearl.json",
                           "solid_blue.json", "silver_metallic.json"}) {
    const std::string file = dir + "/" + name;
    if (!std::filesystem::exists(file)) continue;
    const nacre::Paint pp = *nacre::LoadPaint(file);
    FastModelOptions o;
    o.threads = hw;
    const auto q = Astm();
    const size_t nw = o.wavelengths.size();
    std::vector<double> single, rest;
    EvalAstmParts(pp, o, &single, &rest);
    double fmax = 0;
    for (size_t i = 0; i < rest.size(); ++i) fmax = std::max(fmax, single[i] + rest[i]);
    std::printf("| %s |", name);
    for (size_t step : {2, 4}) {
      double e = 0;
      for (size_t g = 0; g < q.size(); ++g)
        for (size_t l = 0; l < nw; ++l) {
          const size_t l0 = std::min(l / step * step, (nw - 1) / step * step - step), l1 = l0 + step;
          if (l1 >= nw) continue;
          const double t = static_cast<double>(l - l0) / static_cast<double>(step);
          const double interp = rest[g * nw + l0] * (1 - t) + rest[g * nw + l1] * t;
          const double f = single[g * nw + l] + rest[g * nw + l];
          e = std::max(e, std::abs(interp - rest[g * nw + l]) / std::max(f, 1e-3 * fmax));
        }
      std::printf(" %.2e |", e);
    }
    std::printf("\n");
  }
  std::printf(
      "\nOrders 0 .. k-1 on 8 + 8 nodes, orders >= k on 4 + 4 (%s, against the section 3 reference):\n\n",
      std::filesystem::path(pearl).filename().c_str());
  std::printf("| k | max rel. error | 8 + 8 alone | 4 + 4 alone |\n|---|---|---|---|\n");
  {
    auto parts = [&](int nodes, int max_orders, std::vector<double>* single, std::vector<double>* rest) {
      FastModelOptions o;
      o.SetQuadrature(nodes);
      o.refine_for_narrow_lobes = false;
      o.threads = hw;
      if (max_orders > 0) o.max_fourier_orders = max_orders;
      EvalAstmParts(paint, o, single, rest);
    };
    std::vector<double> s8, r8, s4, r4, tmp;
    parts(8, 0, &s8, &r8);
    parts(4, 0, &s4, &r4);
    std::vector<double> f8(s8.size()), f4(s8.size());
    for (size_t i = 0; i < f8.size(); ++i) {
      f8[i] = s8[i] + r8[i];
      f4[i] = s4[i] + r4[i];
    }
    for (int k : {1, 2, 3}) {
      std::vector<double> r8k, r4k;
      parts(8, k, &tmp, &r8k);
      parts(4, k, &tmp, &r4k);
      std::vector<double> f(s8.size());
      for (size_t i = 0; i < f.size(); ++i) f[i] = s8[i] + r8k[i] + (r4[i] - r4k[i]);
      std::printf("| %d | %.2e | %.2e | %.2e |\n", k, MaxRelError(f, ref), MaxRelError(f8, ref),
                  MaxRelError(f4, ref));
    }
  }

  SectionScatteringOrders(paint, pearl, hw);

  std::printf(
      "\n## 4. Scaling with the number of layers (copies of the pearl's flake layer), 6 ASTM geometries, 41 "
      "wavelengths, 1 thread, cold\n\n");
  std::printf("| layers | CPU time (ms) |\n|---|---|\n");
  for (int nl : {1, 2, 4, 8}) {
    nacre::Paint p = paint;
    const nacre::Layer base = p.layers.size() > 1 ? p.layers[1] : p.layers[0];
    p.layers.resize(1);
    while (static_cast<int>(p.layers.size()) < nl) p.layers.push_back(base);
    FastModelOptions o;
    o.threads = 1;
    const Timing t = TimeAstm(p, o, quick ? 1 : 3);
    std::printf("| %d | %.2f |\n", nl, t.cold_ms);
  }
  return 0;
}
