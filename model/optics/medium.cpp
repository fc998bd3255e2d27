#include "model/optics/medium.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <system_error>

namespace nacre {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string Shortest(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, static_cast<size_t>(r.ptr - buf));
}

// "'text'" (built by appending: GCC 12 warns falsely (-Wrestrict) on "'" + std::string).
std::string Quote(std::string_view text) {
  std::string q;
  q.reserve(text.size() + 2);
  q.push_back('\'');
  q.append(text);
  q.push_back('\'');
  return q;
}

constexpr const char* kExpected =
    "expected a number (1.5), a complex index n+ki with k >= 0 (0.96+6.69i) or a material name";

}  // namespace

Medium Medium::OfMaterial(const Material* material) {
  NACRE_CHECK(material != nullptr);
  return Medium({1.0, 0.0}, material);
}

std::string Medium::ToString() const { return material_ ? material_->name() : FormatComplexIndex(n_); }

std::string FormatComplexIndex(ComplexIndex n) {
  std::string s = Shortest(n.real());
  if (n.imag() != 0) {
    s.push_back(n.imag() < 0 ? '-' : '+');
    s.append(Shortest(std::abs(n.imag())));
    s.push_back('i');
  }
  return s;
}

StatusOr<ComplexIndex> ParseComplexIndex(std::string_view text) {
  const std::string_view t = Trim(text);
  const std::string quoted = Quote(text);
  const char* const begin = t.data();
  const char* const end = t.data() + t.size();
  double n = 0;
  auto [p, ec] = std::from_chars(begin, end, n);
  if (t.empty() || ec != std::errc()) return Status::Error(quoted + ": " + kExpected);
  double k = 0;
  if (p != end) {
    const char sign = *p;
    if (sign != '+' && sign != '-') return Status::Error(quoted + ": " + kExpected);
    ++p;
    auto [q, ec2] = std::from_chars(p, end, k);
    if (ec2 != std::errc() || q == p || q + 1 != end || *q != 'i') {
      return Status::Error(quoted + ": expected a complex index n+ki, e.g. 0.96+6.69i");
    }
    if (sign == '-') k = -k;
  }
  if (!std::isfinite(n) || !std::isfinite(k)) return Status::Error(quoted + ": the index must be finite");
  if (k < 0) {
    return Status::Error(quoted + ": k = " + Shortest(k) +
                         " < 0; absorbing media have N = n + ik with k >= 0 (time dependence e^{-i omega t}, "
                         "docs/optics.md)");
  }
  if (n < 0) return Status::Error(quoted + ": n = " + Shortest(n) + " < 0; expected n >= 0");
  if (n == 0 && k == 0) return Status::Error(quoted + ": the index 0 is not a medium");
  // No material has optical constants near this at visible wavelengths (metals reach k ~ 10); far larger
  // values overflow the transfer-matrix arithmetic (n^4 and more appear), so they are refused here.
  constexpr double kMaxIndex = 1000;
  if (n > kMaxIndex || k > kMaxIndex) {
    return Status::Error(quoted + ": n and k must be at most " + Shortest(kMaxIndex) +
                         " (no physical medium is near it)");
  }
  // Nor near 0: the transfer matrices divide by N (and by its powers), and a modulus of 1e-126 overflowed
  // them (found by optics_stack_parse_fuzzer). Real media have |N| of order 1 (silver: 0.05 + 3.4i).
  constexpr double kMinIndex = 1e-3;
  if (std::hypot(n, k) < kMinIndex) {
    return Status::Error(quoted + ": |n + ik| must be at least " + Shortest(kMinIndex) +
                         " (no physical medium is near 0)");
  }
  return ComplexIndex(n, k);
}

StatusOr<Medium> ParseMedium(std::string_view text) {
  const std::string_view t = Trim(text);
  if (!t.empty() && (std::isalpha(static_cast<unsigned char>(t.front())) || t.front() == '_')) {
    NACRE_ASSIGN_OR_RETURN(const Material* m, LookupMaterial(t));
    return Medium::OfMaterial(m);
  }
  NACRE_ASSIGN_OR_RETURN(ComplexIndex n, ParseComplexIndex(text));
  return Medium::Constant(n);
}

}  // namespace nacre
