#include "model/core/brdf_cache.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>

namespace nacre {
namespace {

// A smooth BRDF that counts the pairs it is asked for and returns a standard error of 1 % of its value.
class CountingBrdf : public SpectralBrdf {
 public:
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f) const override {
    ++evaluated;
    for (size_t l = 0; l < nm_.size(); ++l)
      f[l] = (0.1 + 0.3 * wi.z() * wo.z() + 0.01 * wo.x()) * (1 + 0.1 * l);
  }
  void EvalBatch(std::span<const Query> queries, std::span<double> f, std::span<double> u) const override {
    ++batches;
    for (size_t q = 0; q < queries.size(); ++q) {
      Eval(queries[q].wi, queries[q].wo, f.subspan(q * nm_.size(), nm_.size()));
      for (size_t l = 0; l < nm_.size(); ++l) u[q * nm_.size() + l] = 0.01 * f[q * nm_.size() + l];
    }
  }
  void SurfaceReflectance(double, std::span<double> r) const override { r[0] = r[1] = r[2] = 0.04; }
  std::string Name() const override { return "counting"; }
  mutable std::atomic<int> evaluated{0}, batches{0};

 private:
  std::vector<double> nm_{450, 550, 650};
};

class BrdfCacheTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("nacre-brdf-cache-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::permissions(dir_, std::filesystem::perms::owner_all, ec);
    std::filesystem::remove_all(dir_, ec);
  }
  std::unique_ptr<DiskCachedBrdf> Cache(std::shared_ptr<CountingBrdf> inner, const std::string& identity,
                                        double snap = 0) {
    auto c = DiskCachedBrdf::Create(std::move(inner), BrdfCacheOptions{dir_.string(), identity, snap});
    EXPECT_TRUE(c.ok()) << c.status().message();
    return std::move(*c);
  }
  std::filesystem::path dir_;
};

const Vector3 kWi = DirectionFromDeg({45, 0}), kWo = DirectionFromDeg({30, 180});

// What one process computed, another reads back exactly, without asking the model.
TEST_F(BrdfCacheTest, SecondRunReadsWhatTheFirstComputed) {
  auto model = std::make_shared<CountingBrdf>();
  std::vector<double> first(3), direct(3), again(3);
  Cache(model, "paint A")->Eval(kWi, kWo, first);
  model->Eval(kWi, kWo, direct);
  EXPECT_EQ(first, direct);
  model->evaluated = 0;
  auto second = Cache(model, "paint A");
  std::vector<double> u(3);
  const SpectralBrdf::Query q{kWi, kWo};
  second->EvalBatch(std::span<const SpectralBrdf::Query>(&q, 1), again, u);
  EXPECT_EQ(model->evaluated.load(), 0);
  EXPECT_EQ(again, first);  // 17 significant digits round-trip a double exactly
  EXPECT_DOUBLE_EQ(u[1], 0.01 * first[1]);
  EXPECT_EQ(second->counters().hits, 1u);
  EXPECT_EQ(second->counters().misses, 0u);
}

// Another identity (another paint, other options) is another entry.
TEST_F(BrdfCacheTest, IdentityIsPartOfTheKey) {
  auto model = std::make_shared<CountingBrdf>();
  std::vector<double> f(3);
  Cache(model, "paint A")->Eval(kWi, kWo, f);
  Cache(model, "paint B")->Eval(kWi, kWo, f);
  EXPECT_EQ(model->evaluated.load(), 2);
  EXPECT_NE(Cache(model, "paint A")->EntryPath(kWi, kWo), Cache(model, "paint B")->EntryPath(kWi, kWo));
}

// A batch's misses reach the model as one batch; its hits do not reach it.
TEST_F(BrdfCacheTest, MissesGoToTheModelInOneBatch) {
  auto model = std::make_shared<CountingBrdf>();
  auto cache = Cache(model, "p");
  std::vector<double> f(3);
  cache->Eval(kWi, kWo, f);
  std::vector<SpectralBrdf::Query> q = {
      {kWi, kWo}, {kWi, DirectionFromDeg({10, 180})}, {kWi, DirectionFromDeg({60, 0})}};
  std::vector<double> fb(9), ub(9);
  model->batches = 0;
  model->evaluated = 0;
  cache->EvalBatch(q, fb, ub);
  EXPECT_EQ(model->batches.load(), 1);
  EXPECT_EQ(model->evaluated.load(), 2);
  EXPECT_EQ(std::vector<double>(fb.begin(), fb.begin() + 3), f);
}

// A damaged entry (cut short, or garbage) is never read: it is computed again and rewritten.
TEST_F(BrdfCacheTest, DamagedEntriesAreRecomputed) {
  auto model = std::make_shared<CountingBrdf>();
  auto cache = Cache(model, "p");
  std::vector<double> f(3), g(3);
  cache->Eval(kWi, kWo, f);
  const std::string path = cache->EntryPath(kWi, kWo);
  std::string text;
  {
    std::ifstream in(path);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  for (const std::string& damaged :
       {text.substr(0, text.size() - 8), std::string("garbage\n"),
        text.substr(0, text.find("values")) + "values 3\n1 0\n2 0\nnan 0\nend\n"}) {
    std::ofstream(path, std::ios::trunc) << damaged;
    model->evaluated = 0;
    auto fresh = Cache(model, "p");
    fresh->Eval(kWi, kWo, g);
    EXPECT_EQ(model->evaluated.load(), 1);
    EXPECT_EQ(g, f);
    EXPECT_EQ(fresh->counters().replaced, 1u);
  }
  model->evaluated = 0;
  Cache(model, "p")->Eval(kWi, kWo, g);  // rewritten: a hit again
  EXPECT_EQ(model->evaluated.load(), 0);
}

// With a snap step, directions within its half-step (an arm's backlash) share an entry, evaluated at the
// grid's direction; phi = 180° and -180° are one direction.
TEST_F(BrdfCacheTest, SnappedDirectionsShareAnEntry) {
  auto model = std::make_shared<CountingBrdf>();
  auto cache = Cache(model, "p", 0.02);
  std::vector<double> a(3), b(3), c(3), at_grid(3);
  cache->Eval(DirectionFromDeg({45.004, -0.003}), DirectionFromDeg({29.996, 180.004}), a);
  cache->Eval(DirectionFromDeg({44.996, 0.002}), DirectionFromDeg({-30.003, 0.0}),
              b);  // -30° at 0 is 30° at 180
  EXPECT_EQ(model->evaluated.load(), 1);
  EXPECT_EQ(a, b);
  model->Eval(kWi, kWo, at_grid);
  for (int l = 0; l < 3; ++l) EXPECT_NEAR(a[l], at_grid[l], 1e-12);
  cache->Eval(DirectionFromDeg({45.02, 0}), kWo, c);  // the next row
  EXPECT_EQ(model->evaluated.load(), 3);
  EXPECT_EQ(cache->Snap(kWo), cache->Snap(DirectionFromDeg({30.001, -179.999})));
}

TEST_F(BrdfCacheTest, RefusesAnUnusableDirectory) {
  auto model = std::make_shared<CountingBrdf>();
  std::filesystem::create_directories(dir_);
  std::ofstream(dir_ / "file") << "x";
  auto c = DiskCachedBrdf::Create(model, BrdfCacheOptions{(dir_ / "file" / "sub").string(), "p", 0});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("cannot be created"), std::string::npos) << c.status().message();
  if (geteuid() != 0) {  // root writes anywhere
    std::filesystem::create_directories(dir_ / "ro");
    chmod((dir_ / "ro").c_str(), 0500);
    c = DiskCachedBrdf::Create(model, BrdfCacheOptions{(dir_ / "ro").string(), "p", 0});
    ASSERT_FALSE(c.ok());
    EXPECT_NE(c.status().message().find("not writable"), std::string::npos) << c.status().message();
    chmod((dir_ / "ro").c_str(), 0700);
  }
  EXPECT_FALSE(DiskCachedBrdf::Create(model, BrdfCacheOptions{dir_.string(), "p", -1}).ok());
  EXPECT_FALSE(DiskCachedBrdf::Create(nullptr, BrdfCacheOptions{dir_.string(), "p", 0}).ok());
}

}  // namespace
}  // namespace nacre
