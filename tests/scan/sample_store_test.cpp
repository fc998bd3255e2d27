#include "drivers/scan/sample_store.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "base/csv.h"

namespace nacre::scan {
namespace {

class SampleStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("nacre_store_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "scan.db").string();
    plan_ = AstmE2194Plan();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  SampleRecord Sample(size_t i) const {
    SampleRecord r;
    r.plan_index = i;
    r.geometry = plan_.geometries[i];
    r.f = {0.1 * static_cast<double>(i), 0.2, 1.0 / 3.0};
    r.u = {0.001, 0.002, 0.003};
    r.t_unix = 1.7e9 + static_cast<double>(i);
    return r;
  }

  std::filesystem::path dir_;
  std::string path_;
  ScanPlan plan_;
  std::vector<double> nm_{400, 500, 600};
};

TEST_F(SampleStoreTest, SamplesRoundTripExactly) {
  auto store = SampleStore::Create(path_, plan_, nm_);
  ASSERT_TRUE(store.ok()) << store.status().message();
  ASSERT_TRUE((*store)->AddSample(Sample(2)).ok());
  ASSERT_TRUE((*store)->AddSample(Sample(0)).ok());
  const auto samples = (*store)->Samples();
  ASSERT_EQ(samples.size(), 2u);
  EXPECT_EQ(samples[0].plan_index, 0u);
  EXPECT_EQ(samples[1].f, Sample(2).f);
  EXPECT_EQ(samples[1].u, Sample(2).u);
  EXPECT_EQ((*store)->CompletedIndices(), (std::set<size_t>{0, 2}));
}

TEST_F(SampleStoreTest, DuplicateAndBadSamplesAreRefused) {
  auto store = SampleStore::Create(path_, plan_, nm_);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE((*store)->AddSample(Sample(1)).ok());
  const Status dup = (*store)->AddSample(Sample(1));
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.message().find("already recorded"), std::string::npos);
  SampleRecord wrong = Sample(3);
  wrong.f.pop_back();
  EXPECT_FALSE((*store)->AddSample(wrong).ok());
  SampleRecord outside = Sample(3);
  outside.plan_index = 99;
  EXPECT_FALSE((*store)->AddSample(outside).ok());
  EXPECT_EQ((*store)->Samples().size(), 1u);
}

TEST_F(SampleStoreTest, CreateRefusesToOverwrite) {
  ASSERT_TRUE(SampleStore::Create(path_, plan_, nm_).ok());
  auto again = SampleStore::Create(path_, plan_, nm_);
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.status().message().find("already exists"), std::string::npos);
}

TEST_F(SampleStoreTest, ResumeChecksPlanAndGrid) {
  { ASSERT_TRUE(SampleStore::Create(path_, plan_, nm_).ok()); }
  EXPECT_TRUE(SampleStore::OpenForResume(path_, plan_, nm_).ok());
  EXPECT_FALSE(SampleStore::OpenForResume(path_, plan_, {400, 500}).ok());
  ScanPlan other = plan_;
  other.geometries[3].out.theta_deg += 1;
  auto r = SampleStore::OpenForResume(path_, other, nm_);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("geometry 3"), std::string::npos);
  EXPECT_FALSE(SampleStore::OpenForResume((dir_ / "none.db").string(), plan_, nm_).ok());
}

// A process killed right after AddSample returns must leave that sample in the store: the writer child
// records samples 0..2 and is killed with SIGKILL (no destructors, no flush); the parent then resumes.
TEST_F(SampleStoreTest, SamplesSurviveAKilledWriter) {
  { ASSERT_TRUE(SampleStore::Create(path_, plan_, nm_).ok()); }
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto store = SampleStore::OpenForResume(path_, plan_, nm_);
    if (!store.ok()) ::_exit(3);
    for (size_t i = 0; i < 3; ++i)
      if (!(*store)->AddSample(Sample(i)).ok()) ::_exit(4);
    ::kill(::getpid(), SIGKILL);
    ::_exit(5);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status)) << "writer exited with " << WEXITSTATUS(status);
  auto resumed = SampleStore::OpenForResume(path_, plan_, nm_);
  ASSERT_TRUE(resumed.ok()) << resumed.status().message();
  EXPECT_EQ((*resumed)->CompletedIndices(), (std::set<size_t>{0, 1, 2}));
  EXPECT_EQ((*resumed)->Samples()[2].f, Sample(2).f);
}

TEST_F(SampleStoreTest, ExportCsvHasTheSamplesFormat) {
  auto store = SampleStore::Create(path_, plan_, nm_);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE((*store)->AddSample(Sample(4)).ok());
  ASSERT_TRUE((*store)->AddFailure({5, "motor stall on detector zenith", 1.7e9}).ok());
  const std::string csv = (dir_ / "samples.csv").string();
  ASSERT_TRUE((*store)->ExportCsv(csv).ok());
  auto table = ReadCsvFile(csv, {"theta_i", "phi_i", "theta_o", "phi_o", "f_400", "f_600", "u_400", "u_600"});
  ASSERT_TRUE(table.ok()) << table.status().message();
  ASSERT_EQ(table->rows.size(), 1u);
  EXPECT_EQ(table->rows[0][2], plan_.geometries[4].out.theta_deg);
  EXPECT_EQ(table->rows[0][table->Column("f_600")], 1.0 / 3.0);
  ASSERT_EQ((*store)->Failures().size(), 1u);
  EXPECT_EQ((*store)->Failures()[0].reason, "motor stall on detector zenith");
}

// A second writer is refused while the first holds the store (issue 18: two `nacre scan` on one store
// would each add samples of their own run); readers are not blocked, and the lock goes with the first.
TEST_F(SampleStoreTest, SecondWriterIsRefusedWhileTheFirstRuns) {
  const std::vector<double> nm = {400, 500, 600};
  auto first = SampleStore::Create(path_, plan_, nm);
  ASSERT_TRUE(first.ok()) << first.status().message();
  ASSERT_TRUE((*first)->AddSample(Sample(0)).ok());
  auto second = SampleStore::OpenForResume(path_, plan_, nm);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(
      second.status().message(),
      path_ +
          ": another nacre scan is writing this sample store; wait for it to end, or choose another --out");
  auto reader = SampleStore::OpenReadOnly(path_);
  ASSERT_TRUE(reader.ok()) << reader.status().message();
  EXPECT_EQ((*reader)->CompletedIndices().size(), 1u);
  reader->reset();
  ASSERT_TRUE((*first)->AddSample(Sample(1)).ok());  // the refused opener took none of the first's locks
  first->reset();
  auto resumed = SampleStore::OpenForResume(path_, plan_, nm);
  ASSERT_TRUE(resumed.ok()) << resumed.status().message();
  EXPECT_EQ((*resumed)->CompletedIndices().size(), 2u);
}

// The lock is the kernel's: a writer killed with SIGKILL leaves none behind.
TEST_F(SampleStoreTest, KilledWriterLeavesNoLock) {
  const std::vector<double> nm = {400, 500, 600};
  ASSERT_TRUE(SampleStore::Create(path_, plan_, nm).ok());
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // The parent's probes hold the store for moments: try until this writer has it.
    for (int i = 0; i < 1000; ++i) {
      auto s = SampleStore::OpenForResume(path_, plan_, nm);
      if (s.ok()) {
        ::pause();  // holds the store until killed
        ::_exit(0);
      }
      ::usleep(2000);
    }
    ::_exit(3);
  }
  // Wait until the child holds the store (a second writer is refused), then kill it.
  bool held = false;
  for (int i = 0; i < 200 && !held; ++i) {
    auto probe = SampleStore::OpenForResume(path_, plan_, nm);
    held = !probe.ok();
    if (!held) {
      probe->reset();
      ::usleep(10000);
    }
  }
  EXPECT_TRUE(held);
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  auto after = SampleStore::OpenForResume(path_, plan_, nm);
  EXPECT_TRUE(after.ok()) << after.status().message();
}

}  // namespace
}  // namespace nacre::scan
