// SampleStore: the durable record of one scan, written as samples arrive so that no measurement is lost
// and an interrupted scan resumes without losing or repeating a sample.
//
// Why SQLite (and not an append-only file with fsync): each sample is committed in its own transaction
// with synchronous=FULL in WAL mode, so a kill or power loss at any instant leaves either the whole sample
// or nothing, never a torn row; "which plan positions are done" is one query; a duplicate is refused by a
// primary key rather than by parsing a file's tail; and the same file keeps the plan, the metadata, the
// references and the failures beside the samples for audit. The CSV the user asked for is exported from
// it (ExportCsv), so the CSV can always be rebuilt.
//
// Layout: plan(idx, theta_i, phi_i, theta_o, phi_o), samples(idx PRIMARY KEY, f BLOB, u BLOB, t_unix,
// attempts, info JSON), failures(idx, reason, t_unix), refs(kind, t_unix, values BLOB, info JSON),
// meta(key PRIMARY KEY, value). Spectra are little-endian float64 blobs on the store's wavelengths.
#pragma once

#include <functional>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "base/status.h"
#include "drivers/scan/plan.h"

struct sqlite3;

namespace nacre::scan {

struct SampleRecord {
  size_t plan_index = 0;
  Geometry geometry;
  std::vector<double> f;  // BRDF, sr^-1, one per wavelength
  std::vector<double> u;  // standard uncertainty, sr^-1
  double t_unix = 0;
  int attempts = 1;
  std::string info_json = "{}";  // integration times, exposures, temperatures...
};

struct FailureRecord {
  size_t plan_index = 0;
  std::string reason;
  double t_unix = 0;
};

class SampleStore {
 public:
  ~SampleStore();
  SampleStore(const SampleStore&) = delete;
  SampleStore& operator=(const SampleStore&) = delete;

  // A new store at `path` (which must not exist) for this plan and wavelength grid. Create and OpenForResume
  // hold the store for writing until it is destroyed: a second writer (another `nacre scan`, or a second
  // store in this process) is refused with a message naming the file. Readers are never blocked.
  static StatusOr<std::unique_ptr<SampleStore>> Create(const std::string& path, const ScanPlan& plan,
                                                       const std::vector<double>& wavelengths_nm);
  // An existing store, to resume: fails unless its plan and wavelengths equal these.
  static StatusOr<std::unique_ptr<SampleStore>> OpenForResume(const std::string& path, const ScanPlan& plan,
                                                              const std::vector<double>& wavelengths_nm);
  // Read-only access to a finished or interrupted scan.
  static StatusOr<std::unique_ptr<SampleStore>> OpenReadOnly(const std::string& path);

  // Durable on return (committed and synced). Refuses a second sample for the same plan index.
  Status AddSample(const SampleRecord& sample);
  Status AddFailure(const FailureRecord& failure);
  Status AddReference(const std::string& kind, const std::vector<double>& values,
                      const std::string& info_json);
  Status SetMeta(const std::string& key, const std::string& value);
  StatusOr<std::string> GetMeta(const std::string& key) const;  // empty string when absent

  std::set<size_t> CompletedIndices() const;
  std::vector<SampleRecord> Samples() const;  // in plan order
  // Calls fn for each sample in plan order, one record in memory at a time.
  void ForEachSample(const std::function<void(const SampleRecord&)>& fn) const;
  std::vector<FailureRecord> Failures() const;
  const ScanPlan& plan() const { return plan_; }
  const std::vector<double>& wavelengths_nm() const { return wavelengths_nm_; }

  // Writes the samples as CSV (theta_i,phi_i,theta_o,phi_o,f_<nm>...,u_<nm>...) to `path` atomically
  // (a temporary file, fsync, rename), streaming them from the database (memory independent of their
  // number). Its cost grows with the samples: a scan re-exports on a schedule, not after every sample.
  Status ExportCsv(const std::string& path) const;

 private:
  SampleStore(sqlite3* db, ScanPlan plan, std::vector<double> wavelengths_nm);
  Status Exec(const std::string& sql) const;
  static StatusOr<std::unique_ptr<SampleStore>> Open(const std::string& path, int flags);
  Status LoadPlanAndGrid();
  Status LockForWriting(const std::string& path);

  sqlite3* db_ = nullptr;  // owned
  int lock_fd_ = -1;       // owned: a descriptor of the database file holding flock(LOCK_EX), writers only
  ScanPlan plan_;
  std::vector<double> wavelengths_nm_;
};

// The CSV header of a samples file for these wavelengths.
std::vector<std::string> SamplesCsvHeader(const std::vector<double>& wavelengths_nm);

}  // namespace nacre::scan
