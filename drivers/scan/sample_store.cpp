#include "drivers/scan/sample_store.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "base/csv.h"

namespace nacre::scan {
namespace {

// RAII prepared statement.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) {
    ok_ = sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) == SQLITE_OK;
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  bool ok() const { return ok_; }
  sqlite3_stmt* get() { return stmt_; }

 private:
  sqlite3_stmt* stmt_ = nullptr;
  bool ok_ = false;
};

std::string Blob(const std::vector<double>& v) {
  std::string b(v.size() * sizeof(double), '\0');
  std::memcpy(b.data(), v.data(), b.size());  // the host is little-endian (x86-64, ARM64 Linux)
  return b;
}

std::vector<double> Unblob(const void* data, int bytes) {
  std::vector<double> v(static_cast<size_t>(bytes) / sizeof(double));
  if (bytes > 0) std::memcpy(v.data(), data, v.size() * sizeof(double));
  return v;
}

Status SqlError(sqlite3* db, const std::string& what) {
  return Status::Error(what + ": " + (db ? sqlite3_errmsg(db) : "out of memory"));
}

}  // namespace

SampleStore::SampleStore(sqlite3* db, ScanPlan plan, std::vector<double> wavelengths_nm)
    : db_(db), plan_(std::move(plan)), wavelengths_nm_(std::move(wavelengths_nm)) {}

SampleStore::~SampleStore() {
  sqlite3_close(db_);
  if (lock_fd_ >= 0) ::close(lock_fd_);  // after SQLite's own descriptors are closed (see LockForWriting)
}

Status SampleStore::LockForWriting(const std::string& path) {
  // flock(2) on a descriptor of the database file itself: independent of the fcntl(2) locks SQLite takes
  // on Linux, released by the kernel when the process ends (a killed scan leaves no stale lock), and held
  // per open file, so a second store in the same process is refused too. Closing a descriptor of the file
  // drops this process's fcntl locks on it, so lock_fd_ stays open until SQLite's connection is closed.
  lock_fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (lock_fd_ < 0) return Status::Error(path + ": cannot open to lock it: " + std::strerror(errno));
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    if (e == EWOULDBLOCK)
      return Status::Error(path +
                           ": another nacre scan is writing this sample store; wait for it to end, or "
                           "choose another --out");
    return Status::Error(path + ": cannot lock the sample store: " + std::strerror(e));
  }
  return Status::Ok();
}

Status SampleStore::Exec(const std::string& sql) const {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    return Status::Error("sample store: " + msg);
  }
  return Status::Ok();
}

StatusOr<std::unique_ptr<SampleStore>> SampleStore::Open(const std::string& path, int flags) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, flags, nullptr) != SQLITE_OK) {
    Status s = SqlError(db, path + ": cannot open the sample store");
    sqlite3_close(db);
    return s;
  }
  sqlite3_busy_timeout(db, 2000);
  return std::unique_ptr<SampleStore>(new SampleStore(db, {}, {}));
}

StatusOr<std::unique_ptr<SampleStore>> SampleStore::Create(const std::string& path, const ScanPlan& plan,
                                                           const std::vector<double>& wavelengths_nm) {
  struct stat st;
  if (::stat(path.c_str(), &st) == 0)
    return Status::Error(path + ": already exists; resume it with --resume or choose another --out");
  NACRE_ASSIGN_OR_RETURN(auto store, Open(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE));
  SampleStore& s = *store;
  NACRE_RETURN_IF_ERROR(s.LockForWriting(path));
  NACRE_RETURN_IF_ERROR(s.Exec(
      "PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL;"
      "CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);"
      "CREATE TABLE grid(i INTEGER PRIMARY KEY, nm REAL NOT NULL);"
      "CREATE TABLE plan(idx INTEGER PRIMARY KEY, theta_i REAL, phi_i REAL, theta_o REAL, phi_o REAL);"
      "CREATE TABLE samples(idx INTEGER PRIMARY KEY REFERENCES plan(idx), f BLOB NOT NULL, u BLOB NOT NULL,"
      "  t_unix REAL, attempts INTEGER, info TEXT);"
      "CREATE TABLE failures(id INTEGER PRIMARY KEY AUTOINCREMENT, idx INTEGER, reason TEXT, t_unix REAL);"
      "CREATE TABLE refs(id INTEGER PRIMARY KEY AUTOINCREMENT, kind TEXT, t_unix REAL, v BLOB, info TEXT);"
      "BEGIN;"));
  {
    Statement g(s.db_, "INSERT INTO grid(i, nm) VALUES(?, ?)");
    for (size_t i = 0; i < wavelengths_nm.size(); ++i) {
      sqlite3_bind_int64(g.get(), 1, static_cast<sqlite3_int64>(i));
      sqlite3_bind_double(g.get(), 2, wavelengths_nm[i]);
      if (sqlite3_step(g.get()) != SQLITE_DONE) return SqlError(s.db_, "sample store: writing the grid");
      sqlite3_reset(g.get());
    }
    Statement p(s.db_, "INSERT INTO plan(idx, theta_i, phi_i, theta_o, phi_o) VALUES(?, ?, ?, ?, ?)");
    for (size_t i = 0; i < plan.geometries.size(); ++i) {
      const Geometry& geo = plan.geometries[i];
      sqlite3_bind_int64(p.get(), 1, static_cast<sqlite3_int64>(i));
      sqlite3_bind_double(p.get(), 2, geo.in.theta_deg);
      sqlite3_bind_double(p.get(), 3, geo.in.phi_deg);
      sqlite3_bind_double(p.get(), 4, geo.out.theta_deg);
      sqlite3_bind_double(p.get(), 5, geo.out.phi_deg);
      if (sqlite3_step(p.get()) != SQLITE_DONE) return SqlError(s.db_, "sample store: writing the plan");
      sqlite3_reset(p.get());
    }
  }
  NACRE_RETURN_IF_ERROR(s.Exec("COMMIT;"));
  NACRE_RETURN_IF_ERROR(s.SetMeta("plan_name", plan.name));
  s.plan_ = plan;
  s.wavelengths_nm_ = wavelengths_nm;
  return store;
}

Status SampleStore::LoadPlanAndGrid() {
  wavelengths_nm_.clear();
  plan_.geometries.clear();
  {
    Statement g(db_, "SELECT nm FROM grid ORDER BY i");
    if (!g.ok()) return SqlError(db_, "sample store: not a Nacre sample store (no grid table)");
    while (sqlite3_step(g.get()) == SQLITE_ROW) wavelengths_nm_.push_back(sqlite3_column_double(g.get(), 0));
  }
  Statement p(db_, "SELECT theta_i, phi_i, theta_o, phi_o FROM plan ORDER BY idx");
  if (!p.ok()) return SqlError(db_, "sample store: not a Nacre sample store (no plan table)");
  while (sqlite3_step(p.get()) == SQLITE_ROW) {
    plan_.geometries.push_back({{sqlite3_column_double(p.get(), 0), sqlite3_column_double(p.get(), 1)},
                                {sqlite3_column_double(p.get(), 2), sqlite3_column_double(p.get(), 3)}});
  }
  auto name = GetMeta("plan_name");
  if (name.ok()) plan_.name = *name;
  return Status::Ok();
}

StatusOr<std::unique_ptr<SampleStore>> SampleStore::OpenForResume(const std::string& path,
                                                                  const ScanPlan& plan,
                                                                  const std::vector<double>& wavelengths_nm) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return Status::Error(path + ": no sample store to resume");
  NACRE_ASSIGN_OR_RETURN(auto store, Open(path, SQLITE_OPEN_READWRITE));
  SampleStore& s = *store;
  NACRE_RETURN_IF_ERROR(s.LockForWriting(path));
  NACRE_RETURN_IF_ERROR(s.Exec("PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL;"));
  NACRE_RETURN_IF_ERROR(s.LoadPlanAndGrid().WithContext(path));
  if (s.wavelengths_nm_ != wavelengths_nm)
    return Status::Error(path + ": was recorded on another wavelength grid; cannot resume with this one");
  if (s.plan_.geometries.size() != plan.geometries.size())
    return Status::Error(path + ": was recorded for a plan of " + std::to_string(s.plan_.geometries.size()) +
                         " geometries; this plan has " + std::to_string(plan.geometries.size()));
  for (size_t i = 0; i < plan.geometries.size(); ++i) {
    const Geometry &a = s.plan_.geometries[i], &b = plan.geometries[i];
    if (a.in.theta_deg != b.in.theta_deg || a.in.phi_deg != b.in.phi_deg ||
        a.out.theta_deg != b.out.theta_deg || a.out.phi_deg != b.out.phi_deg)
      return Status::Error(path + ": plan geometry " + std::to_string(i) + " differs from the recorded plan");
  }
  return store;
}

StatusOr<std::unique_ptr<SampleStore>> SampleStore::OpenReadOnly(const std::string& path) {
  NACRE_ASSIGN_OR_RETURN(auto store, Open(path, SQLITE_OPEN_READONLY));
  NACRE_RETURN_IF_ERROR((store)->LoadPlanAndGrid().WithContext(path));
  return store;
}

Status SampleStore::AddSample(const SampleRecord& r) {
  if (r.plan_index >= plan_.geometries.size())
    return Status::Error("sample store: plan index " + std::to_string(r.plan_index) + " is outside the plan");
  if (r.f.size() != wavelengths_nm_.size() || r.u.size() != wavelengths_nm_.size())
    return Status::Error("sample store: sample has " + std::to_string(r.f.size()) + " values; expected " +
                         std::to_string(wavelengths_nm_.size()));
  Statement st(db_, "INSERT INTO samples(idx, f, u, t_unix, attempts, info) VALUES(?, ?, ?, ?, ?, ?)");
  const std::string fb = Blob(r.f), ub = Blob(r.u);
  sqlite3_bind_int64(st.get(), 1, static_cast<sqlite3_int64>(r.plan_index));
  sqlite3_bind_blob(st.get(), 2, fb.data(), static_cast<int>(fb.size()), SQLITE_TRANSIENT);
  sqlite3_bind_blob(st.get(), 3, ub.data(), static_cast<int>(ub.size()), SQLITE_TRANSIENT);
  sqlite3_bind_double(st.get(), 4, r.t_unix);
  sqlite3_bind_int(st.get(), 5, r.attempts);
  sqlite3_bind_text(st.get(), 6, r.info_json.c_str(), -1, SQLITE_TRANSIENT);
  const int rc = sqlite3_step(st.get());
  if (rc == SQLITE_CONSTRAINT)
    return Status::Error("sample store: plan index " + std::to_string(r.plan_index) + " is already recorded");
  if (rc != SQLITE_DONE) return SqlError(db_, "sample store: writing a sample");
  return Status::Ok();
}

Status SampleStore::AddFailure(const FailureRecord& r) {
  Statement st(db_, "INSERT INTO failures(idx, reason, t_unix) VALUES(?, ?, ?)");
  sqlite3_bind_int64(st.get(), 1, static_cast<sqlite3_int64>(r.plan_index));
  sqlite3_bind_text(st.get(), 2, r.reason.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_double(st.get(), 3, r.t_unix);
  if (sqlite3_step(st.get()) != SQLITE_DONE) return SqlError(db_, "sample store: writing a failure");
  return Status::Ok();
}

Status SampleStore::AddReference(const std::string& kind, const std::vector<double>& values,
                                 const std::string& info_json) {
  Statement st(db_, "INSERT INTO refs(kind, t_unix, v, info) VALUES(?, strftime('%s','now'), ?, ?)");
  const std::string b = Blob(values);
  sqlite3_bind_text(st.get(), 1, kind.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_blob(st.get(), 2, b.data(), static_cast<int>(b.size()), SQLITE_TRANSIENT);
  sqlite3_bind_text(st.get(), 3, info_json.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(st.get()) != SQLITE_DONE) return SqlError(db_, "sample store: writing a reference");
  return Status::Ok();
}

Status SampleStore::SetMeta(const std::string& key, const std::string& value) {
  Statement st(
      db_, "INSERT INTO meta(key, value) VALUES(?, ?) ON CONFLICT(key) DO UPDATE SET value=excluded.value");
  sqlite3_bind_text(st.get(), 1, key.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st.get(), 2, value.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(st.get()) != SQLITE_DONE) return SqlError(db_, "sample store: writing metadata");
  return Status::Ok();
}

StatusOr<std::string> SampleStore::GetMeta(const std::string& key) const {
  Statement st(db_, "SELECT value FROM meta WHERE key = ?");
  if (!st.ok()) return SqlError(db_, "sample store: reading metadata");
  sqlite3_bind_text(st.get(), 1, key.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(st.get()) == SQLITE_ROW)
    return std::string(reinterpret_cast<const char*>(sqlite3_column_text(st.get(), 0)));
  return std::string();
}

std::set<size_t> SampleStore::CompletedIndices() const {
  std::set<size_t> done;
  Statement st(db_, "SELECT idx FROM samples");
  while (st.ok() && sqlite3_step(st.get()) == SQLITE_ROW)
    done.insert(static_cast<size_t>(sqlite3_column_int64(st.get(), 0)));
  return done;
}

std::vector<SampleRecord> SampleStore::Samples() const {
  std::vector<SampleRecord> out;
  ForEachSample([&](const SampleRecord& r) { out.push_back(r); });
  return out;
}

void SampleStore::ForEachSample(const std::function<void(const SampleRecord&)>& fn) const {
  Statement st(db_, "SELECT idx, f, u, t_unix, attempts, info FROM samples ORDER BY idx");
  while (st.ok() && sqlite3_step(st.get()) == SQLITE_ROW) {
    SampleRecord r;
    r.plan_index = static_cast<size_t>(sqlite3_column_int64(st.get(), 0));
    if (r.plan_index < plan_.geometries.size()) r.geometry = plan_.geometries[r.plan_index];
    r.f = Unblob(sqlite3_column_blob(st.get(), 1), sqlite3_column_bytes(st.get(), 1));
    r.u = Unblob(sqlite3_column_blob(st.get(), 2), sqlite3_column_bytes(st.get(), 2));
    r.t_unix = sqlite3_column_double(st.get(), 3);
    r.attempts = sqlite3_column_int(st.get(), 4);
    const unsigned char* info = sqlite3_column_text(st.get(), 5);
    r.info_json = info ? reinterpret_cast<const char*>(info) : "{}";
    fn(r);
  }
}

std::vector<FailureRecord> SampleStore::Failures() const {
  std::vector<FailureRecord> out;
  Statement st(db_, "SELECT idx, reason, t_unix FROM failures ORDER BY id");
  while (st.ok() && sqlite3_step(st.get()) == SQLITE_ROW) {
    FailureRecord r;
    r.plan_index = static_cast<size_t>(sqlite3_column_int64(st.get(), 0));
    const unsigned char* reason = sqlite3_column_text(st.get(), 1);
    r.reason = reason ? reinterpret_cast<const char*>(reason) : "";
    r.t_unix = sqlite3_column_double(st.get(), 2);
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<std::string> SamplesCsvHeader(const std::vector<double>& wavelengths_nm) {
  std::vector<std::string> h{"theta_i", "phi_i", "theta_o", "phi_o"};
  auto name = [](double nm) {
    std::ostringstream os;
    os << nm;
    return os.str();
  };
  for (double nm : wavelengths_nm) h.push_back("f_" + name(nm));
  for (double nm : wavelengths_nm) h.push_back("u_" + name(nm));
  return h;
}

Status SampleStore::ExportCsv(const std::string& path) const {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return Status::Error(tmp + ": cannot open for writing");
    WriteCsvHeader(out, SamplesCsvHeader(wavelengths_nm_));
    std::vector<double> row;
    ForEachSample([&](const SampleRecord& r) {
      row = {r.geometry.in.theta_deg, r.geometry.in.phi_deg, r.geometry.out.theta_deg,
             r.geometry.out.phi_deg};
      row.insert(row.end(), r.f.begin(), r.f.end());
      row.insert(row.end(), r.u.begin(), r.u.end());
      WriteCsvRow(out, row);
    });
    out.flush();
    if (!out) return Status::Error(tmp + ": write failed");
  }
  const int fd = ::open(tmp.c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    return Status::Error(path + ": cannot replace with the new export: " + std::strerror(errno));
  return Status::Ok();
}

}  // namespace nacre::scan
