// libFuzzer target for the CSV readers users feed the tools: the numeric table (geometries, colour pairs,
// spectra: ParseCsv) and the BRDF samples file (ParseSamplesCsv, the fit's and the scan's input). Each
// must return a value or a Status that says something for any input, never crash, hang or trip a
// sanitizer; what they accept keeps the promises of their headers, and samples written back read back
// the same.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "base/csv.h"
#include "model/fit/samples.h"

namespace {

void CheckTable(const std::string& text) {
  auto t = nacre::ParseCsv(text, "fuzz", {"theta_i", "phi_i", "theta_o", "phi_o"});
  if (!t.ok()) {
    if (t.status().message().empty()) std::abort();
    return;
  }
  if (t->rows.size() != t->line_numbers.size()) std::abort();
  for (const char* name : {"theta_i", "phi_i", "theta_o", "phi_o"})
    if (t->Column(name) < 0) std::abort();
  for (const auto& row : t->rows) {
    if (row.size() != t->header.size()) std::abort();
    for (double v : row)
      if (!std::isfinite(v)) std::abort();
  }
}

void CheckSamples(const std::string& text) {
  auto s = nacre::ParseSamplesCsv(text, "fuzz");
  if (!s.ok()) {
    if (s.status().message().empty()) std::abort();
    return;
  }
  for (size_t l = 1; l < s->wavelengths_nm.size(); ++l)
    if (!(s->wavelengths_nm[l] > s->wavelengths_nm[l - 1])) std::abort();
  for (const nacre::BrdfSample& b : s->samples) {
    if (b.f.size() != s->wavelengths_nm.size() || b.u.size() != b.f.size()) std::abort();
    for (size_t l = 0; l < b.f.size(); ++l)
      if (!std::isfinite(b.f[l]) || !(b.u[l] > 0) || !std::isfinite(b.u[l])) std::abort();
    if (!(b.geometry.in.theta_deg >= 0 && b.geometry.in.theta_deg < 90)) std::abort();
    if (!(b.geometry.out.theta_deg >= 0 && b.geometry.out.theta_deg < 90)) std::abort();
  }
  // Written (full precision) and read again: the same set.
  auto again = nacre::ParseSamplesCsv(nacre::SamplesCsvText(*s), "fuzz (written back)");
  if (!again.ok() || again->wavelengths_nm != s->wavelengths_nm || again->samples.size() != s->samples.size())
    std::abort();
  for (size_t i = 0; i < s->samples.size(); ++i)
    if (again->samples[i].f != s->samples[i].f || again->samples[i].u != s->samples[i].u) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  CheckTable(text);
  CheckSamples(text);
  return 0;
}
