#include "apps/nacre/scan_online_fit.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cmath>
#include <exception>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <system_error>

#include "apps/nacre/cli.h"
#include "base/csv.h"

namespace nacre::cli {
namespace {

std::string FormatValue(double v) {
  if (!std::isfinite(v)) return "?";
  std::ostringstream s;
  s << std::setprecision(5) << v;
  return s.str();
}

}  // namespace

OnlineFit::OnlineFit(std::unique_ptr<Fitter> fitter, Paths paths, size_t min_samples, std::mutex* print_mutex,
                     Observer observer)
    : fitter_(std::move(fitter)),
      paths_(std::move(paths)),
      min_samples_(min_samples),
      print_(print_mutex),
      observer_(std::move(observer)) {
  log_.open(paths_.log, std::ios::trunc);
  if (!log_) throw BadInput(paths_.log + ": cannot open for writing");
  log_ << "n";
  for (const FreeParameter& p : fitter_->parameters())
    log_ << "," << p.path << ",u(" << p.path << "),u_scaled(" << p.path << ")";
  log_ << ",mean_dE00,max_dE00,reduced_chi2,iterations,model_evaluations,seconds,status\n";
  std::ostringstream head;
  head << "on-line fit of " << fitter_->parameters().size()
       << " parameter(s), refitted after each sample (value ± standard uncertainty x max(1, Birge ratio)):";
  for (size_t j = 0; j < fitter_->parameters().size(); ++j)
    head << (j ? ", " : " ") << "p" << j + 1 << " = " << fitter_->parameters()[j].path;
  if (min_samples_ > 1) head << "; the first refit after " << min_samples_ << " samples";
  Print(head.str());
  worker_ = std::thread([this] {
    // Below the scan's priority (Linux: nice is per thread, and the fast model's own threads inherit
    // it), so that the fit takes only the CPU the rig's I/O leaves.
    setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);
    Loop();
  });
}

void OnlineFit::Push(std::vector<BrdfSample> samples, size_t done, size_t total) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.push_back({std::move(samples), done, total});
  }
  wake_.notify_one();
}

int OnlineFit::Finish() {
  size_t queued = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queued = queue_.size() + (busy_ ? 1 : 0);
    finishing_ = true;
  }
  if (queued > 0) Print("on-line fit: " + std::to_string(queued) + " refit(s) still to run after the scan");
  wake_.notify_one();
  if (worker_.joinable()) worker_.join();
  return failures_;
}

void OnlineFit::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  if (worker_.joinable()) worker_.join();
}

void OnlineFit::Print(const std::string& line) {
  std::lock_guard<std::mutex> lock(*print_);
  std::cout << line << std::endl;
}

void OnlineFit::Loop() {
  for (;;) {
    Item item;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return stop_ || finishing_ || !queue_.empty(); });
      if (stop_ || queue_.empty()) return;
      item = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
    }
    try {
      RefitOne(item);
    } catch (const std::exception& e) {
      failures_++;
      Print("fit " + std::to_string(item.done) + ": refit failed: " + e.what());
    }
    std::lock_guard<std::mutex> lock(mutex_);
    busy_ = false;
  }
}

void OnlineFit::RefitOne(const Item& item) {
  const std::string n = std::to_string(item.done) + "/" + std::to_string(item.total);
  for (const BrdfSample& b : item.samples) {
    const Status added = fitter_->AddSample(b);
    if (!added.ok()) {
      failures_++;
      Print("fit " + n + ": sample not used by the fit: " + added.message());
      Log(item.done, nullptr, "sample not used: " + added.message());
      return;
    }
  }
  if (fitter_->num_samples() < min_samples_) {
    Print("fit " + n + " | waiting for " + std::to_string(min_samples_) + " samples before the first refit");
    Log(item.done, nullptr, "waiting");
    return;
  }
  StatusOr<FitReport> r = fitter_->Refit();
  if (!r.ok()) {
    failures_++;
    Print("fit " + n + ": refit failed (" + r.status().message() +
          "); the next sample refits from the last solution");
    Log(item.done, nullptr, "failed: " + r.status().message());
    return;
  }
  refits_++;
  std::ostringstream line;
  line << "fit " << std::setw(9) << n << " |";
  for (size_t j = 0; j < r->parameters.size(); ++j) {
    const FittedParameter& p = r->parameters[j];
    line << " p" << j + 1 << " " << FormatValue(p.value) << " ± " << FormatValue(p.scaled_uncertainty)
         << (p.at_bound ? " (at bound)" : "") << " |";
  }
  line << " mean dE00 " << std::fixed << std::setprecision(3) << r->mean_delta_e00 << " | " << r->iterations
       << " it, " << r->model_evaluations << " ev, " << std::setprecision(1) << r->seconds << " s";
  Print(line.str());
  const std::string fitted = fitter_->FittedPaintJson();
  Log(item.done, &*r, r->converged ? "converged" : "not converged: " + r->termination, fitted);
  WriteAtomically(paths_.out, fitted);
  if (!paths_.report.empty()) WriteAtomically(paths_.report, FitReportJson(*r));
}

void OnlineFit::Log(size_t done, const FitReport* r, std::string status,
                    const std::string& fitted_paint_json) {
  for (char& c : status)
    if (c == ',' || c == '\n' || c == '"') c = ';';
  log_ << done;
  const size_t np = fitter_->parameters().size();
  for (size_t j = 0; j < np; ++j) {
    if (r) {
      log_ << "," << FormatDouble(r->parameters[j].value) << ","
           << (std::isfinite(r->parameters[j].uncertainty) ? FormatDouble(r->parameters[j].uncertainty)
                                                           : "nan")
           << ","
           << (std::isfinite(r->parameters[j].scaled_uncertainty)
                   ? FormatDouble(r->parameters[j].scaled_uncertainty)
                   : "nan");
    } else {
      log_ << ",,,";
    }
  }
  if (r) {
    log_ << "," << FormatDouble(r->mean_delta_e00) << "," << FormatDouble(r->max_delta_e00) << ","
         << (std::isfinite(r->reduced_chi2) ? FormatDouble(r->reduced_chi2) : "nan") << "," << r->iterations
         << "," << r->model_evaluations << "," << FormatDouble(r->seconds);
  } else {
    log_ << ",,,,,,";
  }
  log_ << "," << status << std::endl;
  if (observer_) observer_(done, r, status, fitted_paint_json);
}

void OnlineFit::WriteAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (!out) {
      Print("fit: cannot write " + tmp);
      return;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) Print("fit: cannot rename " + tmp + " to " + path + ": " + ec.message());
}

}  // namespace nacre::cli
