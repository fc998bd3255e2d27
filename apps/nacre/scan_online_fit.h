// The on-line refit of `nacre scan --fit-start START.json --fit-free PATHS` (docs/fit.md, "On-line fitting
// during a scan"): the composition refitted after each sample while the scan goes on. The scan's callback
// (on the scan's thread) only queues each sample, which the store has already made durable; a worker
// thread owns the Fitter and, for each queued sample in order, adds it and refits warm-started from the
// previous solution, prints one line and logs it (SAMPLES-fit.csv), then rewrites the fitted composition
// (and the report, when asked). A failing refit is reported and the next sample refits from the last good
// solution. Finish() waits for the queue to drain; Stop() (a scan that stopped) abandons what is queued
// after the refit in progress.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "model/fit/fitter.h"
#include "model/fit/samples.h"

namespace nacre::cli {

class OnlineFit {
 public:
  struct Paths {
    std::string out, log, report;  // fitted composition, one CSV row per sample, last report ("": none)
  };
  // Told of each refit on the worker thread, as it is logged: the samples so far, the report (null when
  // the refit did not run or failed), the log's status ("converged", "waiting", "failed: ...") and, with
  // a report, the fitted composition (nacre.paint/1; else empty).
  using Observer = std::function<void(size_t done, const FitReport* report, const std::string& status,
                                      const std::string& fitted_paint_json)>;
  // Opens the log (BadInput if it cannot), prints the header line and starts the worker. The first refit
  // waits for min_samples samples. Lines go to stdout under *print_mutex, which the caller's own output
  // to stdout shares and which must outlive this. `observer` may be empty (the live dashboard's).
  OnlineFit(std::unique_ptr<Fitter> fitter, Paths paths, size_t min_samples, std::mutex* print_mutex,
            Observer observer = nullptr);
  ~OnlineFit() { Stop(); }
  OnlineFit(const OnlineFit&) = delete;
  OnlineFit& operator=(const OnlineFit&) = delete;

  // Queues samples (more than one: the samples a resumed scan already had) for one refit.
  void Push(std::vector<BrdfSample> samples, size_t done, size_t total);
  // Waits until every queued refit has run, then stops the worker. Returns the number of refits that failed.
  int Finish();
  void Stop();
  int refits() const { return refits_; }

 private:
  struct Item {
    std::vector<BrdfSample> samples;
    size_t done = 0, total = 0;
  };

  void Print(const std::string& line);
  void Loop();
  void RefitOne(const Item& item);
  void Log(size_t done, const FitReport* r, std::string status, const std::string& fitted_paint_json = "");
  void WriteAtomically(const std::string& path, const std::string& text);

  std::unique_ptr<Fitter> fitter_;
  Paths paths_;
  size_t min_samples_ = 1;
  std::mutex* print_;
  Observer observer_;
  std::ofstream log_;
  std::thread worker_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Item> queue_;
  bool stop_ = false, finishing_ = false, busy_ = false;
  int failures_ = 0;  // touched by the worker only until it is joined
  int refits_ = 0;
};

}  // namespace nacre::cli
