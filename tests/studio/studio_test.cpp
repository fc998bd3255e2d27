// The paint studio's pieces (docs/studio.md): the numeric fields and the validator's ranges, the file
// names it accepts, a change (the image and ΔE00 move; a refused value leaves the state as it was), and
// saving inside its folder only.
#include "apps/nacre/studio/studio.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace nacre::studio {
namespace {

using json = nlohmann::json;

const std::string kPaint = std::string(NACRE_DATA_DIR) + "/paints/ershov_pearl_over_blue.json";

std::string Read(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const Field* Find(const std::vector<Field>& f, const std::string& path) {
  for (const Field& x : f)
    if (x.path == path) return &x;
  return nullptr;
}

TEST(StudioFields, PathsAndTheValidatorsRanges) {
  const auto fields = NumericFields(Read(kPaint));
  ASSERT_TRUE(fields.ok()) << fields.status().message();
  const Field* pvc = Find(*fields, "layers[2].pigments[0].pvc");
  ASSERT_NE(pvc, nullptr);
  EXPECT_EQ(pvc->value, 0.005);
  EXPECT_EQ(pvc->min, 0.0);
  EXPECT_FALSE(pvc->min_exclusive);
  EXPECT_EQ(pvc->max, 1.0);
  EXPECT_TRUE(pvc->max_exclusive);
  EXPECT_LT(pvc->slider_hi, 1.0);
  const Field* sigma = Find(*fields, "layers[1].flakes[0].orientation_sigma_deg");
  ASSERT_NE(sigma, nullptr);
  EXPECT_EQ(sigma->max, 90.0);
  EXPECT_TRUE(sigma->min_exclusive);
  EXPECT_GT(sigma->slider_lo, 0.0);
  const Field* film = Find(*fields, "layers[1].flakes[0].stack[1].thickness_nm");
  ASSERT_NE(film, nullptr);
  EXPECT_EQ(film->value, 300);
  // No upper bound in the schema: the slider reaches four times the value.
  const Field* thick = Find(*fields, "layers[0].thickness_um");
  ASSERT_NE(thick, nullptr);
  EXPECT_FALSE(thick->max.has_value());
  EXPECT_DOUBLE_EQ(thick->slider_hi, 4 * 26.8);
  // Strings are not fields: the schema tag, names, materials.
  for (const Field& f : *fields) EXPECT_EQ(f.path.find("name"), std::string::npos) << f.path;
  EXPECT_FALSE(NumericFields("{").ok());
}

TEST(StudioFiles, OnlyPlainNamesInTheFolder) {
  EXPECT_TRUE(CheckFileName("edited.json").ok());
  EXPECT_TRUE(CheckFileName("sheet-2_b.txt").ok());
  EXPECT_NE(CheckFileName("/etc/passwd").message().find("absolute"), std::string::npos);
  EXPECT_NE(CheckFileName("../x.json").message().find("leaves"), std::string::npos);
  EXPECT_NE(CheckFileName("a/b.json").message().find("leaves"), std::string::npos);
  EXPECT_NE(CheckFileName("..").message().find("leaves"), std::string::npos);
  EXPECT_FALSE(CheckFileName(".hidden").ok());
  EXPECT_FALSE(CheckFileName("").ok());
  EXPECT_FALSE(CheckFileName("a b").ok());
  EXPECT_FALSE(CheckFileName(std::string(129, 'a')).ok());
}

class StudioTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("studio_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    StudioOptions o;
    o.paint_path = kPaint;
    o.dir = dir_.string();
    o.resolution_deg = 8;
    o.quadrature = 3;
    o.wavelength_step_nm = 40;
    auto s = Studio::Create(o);
    ASSERT_TRUE(s.ok()) << s.status().message();
    studio_ = std::move(s).value();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
  std::unique_ptr<Studio> studio_;
};

TEST_F(StudioTest, AChangeMovesTheImageAndDeltaE) {
  const json before = json::parse(studio_->StateJson());
  const std::string png_before = studio_->Png();
  ASSERT_EQ(png_before.substr(1, 3), "PNG");
  // Against the start paint: nothing to tell apart yet.
  EXPECT_EQ(before["max_dE00"].get<double>(), 0.0);
  ASSERT_EQ(before["rows"].size(), 6u);
  ASSERT_TRUE(studio_->Set(R"({"path": "layers[2].pigments[0].pvc", "value": 0.02})").ok());
  const json after = json::parse(studio_->StateJson());
  EXPECT_GT(after["max_dE00"].get<double>(), 0.5);
  EXPECT_EQ(after["version"].get<int>(), before["version"].get<int>() + 1);
  EXPECT_NE(studio_->Png(), png_before);
  for (const json& f : after["fields"])
    if (f["path"] == "layers[2].pigments[0].pvc") {
      EXPECT_EQ(f["value"].get<double>(), 0.02);
    }
}

TEST_F(StudioTest, BadChangesSayWhyAndChangeNothing) {
  const std::string before = studio_->StateJson();
  EXPECT_EQ(studio_->Set(R"({"path": "layers[2].pigments[0].pvc", "value": 1.5})").message(),
            "layers[2].pigments[0].pvc: 1.5 is outside [0, 1)");
  EXPECT_NE(studio_->Set(R"({"path": "layers[9].pvc", "value": 0.1})").message().find("not a numeric field"),
            std::string::npos);
  EXPECT_NE(studio_->Set(R"({"path": "layers[2].pigments[0].pvc"})").message().find("value"),
            std::string::npos);
  EXPECT_NE(studio_->Set("not json").message().find("JSON object"), std::string::npos);
  EXPECT_EQ(studio_->StateJson(), before);
}

TEST_F(StudioTest, SavesInsideItsFolderOnly) {
  ASSERT_TRUE(studio_->Set(R"({"path": "layers[0].thickness_um", "value": 30})").ok());
  auto saved = studio_->Save(R"({"file": "edited.json", "what": "paint"})");
  ASSERT_TRUE(saved.ok()) << saved.status().message();
  const json doc = json::parse(Read((dir_ / "edited.json").string()));
  EXPECT_EQ(doc["layers"][0]["thickness_um"].get<double>(), 30);
  ASSERT_TRUE(studio_->Save(R"({"file": "sheet.txt", "what": "formulation"})").ok());
  EXPECT_NE(Read((dir_ / "sheet.txt").string()).find("clearcoat"), std::string::npos);
  EXPECT_FALSE(studio_->Save(R"({"file": "../escape.json"})").ok());
  EXPECT_FALSE(std::filesystem::exists(dir_.parent_path() / "escape.json"));
  // A symbolic link in the folder that points out of it is refused, and what it points to is untouched.
  const auto outside = dir_.string() + "-outside.json";
  std::ofstream(outside) << "keep";
  std::filesystem::create_symlink(outside, dir_ / "link.json");
  EXPECT_NE(studio_->Save(R"({"file": "link.json"})").status().message().find("not a regular file"),
            std::string::npos);
  EXPECT_EQ(Read(outside), "keep");
  std::filesystem::remove(outside);
  EXPECT_FALSE(studio_->Save(R"({"file": "x.json", "what": "pdf"})").ok());
  // Nothing else was left behind (no temporary files).
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir_)) files += e.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 2);
}

}  // namespace
}  // namespace nacre::studio
