#include "model/optics/thin_film.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>
#include <sstream>

#include "base/check.h"

namespace nacre {
namespace {

using C = std::complex<double>;
constexpr C kI(0.0, 1.0);

// A 2x2 complex matrix [[a, b], [c, d]].
struct Mat2 {
  C a, b, c, d;
};

inline Mat2 Multiply(const Mat2& x, const Mat2& y) {
  return {x.a * y.a + x.b * y.c, x.a * y.b + x.b * y.d, x.c * y.a + x.d * y.c, x.c * y.b + x.d * y.d};
}

// N cos(theta) = sqrt(N^2 - beta^2) on the branch of a wave that decays along +z (Im >= 0), and for a
// propagating lossless wave the one travelling along +z (Re >= 0).
inline C NormalComponent(C n2_minus_beta2) {
  C q = std::sqrt(n2_minus_beta2);
  if (q.imag() < 0 || (q.imag() == 0 && q.real() < 0)) q = -q;
  return q;
}

bool IsFiniteIndex(C n) { return std::isfinite(n.real()) && std::isfinite(n.imag()); }

std::string IndexText(C n) {
  std::ostringstream os;
  os << n.real();
  if (n.imag() != 0) os << (n.imag() < 0 ? "-" : "+") << std::abs(n.imag()) << "i";
  return os.str();
}

}  // namespace

const char* ToString(StackSide side) { return side == StackSide::kFront ? "front" : "back"; }

ThinFilmResult ThinFilmRT(C n_front, std::span<const FilmLayer> layers, C n_back, double lambda_nm,
                          double cos_theta_i, StackSide side) {
  const bool from_front = side == StackSide::kFront;
  const C n_in = from_front ? n_front : n_back;
  const C n_out = from_front ? n_back : n_front;
  NACRE_CHECK(n_in.imag() == 0 && n_in.real() > 0) << "incident medium " << n_in << " must be lossless";
  NACRE_CHECK(lambda_nm > 0) << lambda_nm;

  ThinFilmResult out;
  cos_theta_i = std::min(cos_theta_i, 1.0);
  if (!(cos_theta_i > 0)) {
    // Grazing incidence: no power crosses a unit area; the limit of any stack with an index contrast.
    out.R = {1, 1};
    out.T = {0, 0};
    out.A = {0, 0};
    return out;
  }
  const double n0 = n_in.real();
  const C beta2 = n0 * n0 * (1 - cos_theta_i * cos_theta_i);  // (n0 sin theta0)^2, conserved (Snell)
  const double k0 = 2 * std::numbers::pi / lambda_nm;         // per nm

  Mat2 ms{1, 0, 0, 1};
  Mat2 mp{1, 0, 0, 1};
  double log_scale = 0;  // sum of Im(delta_j): the matrices below are M_j exp(-Im delta_j)
  const size_t count = layers.size();
  for (size_t idx = 0; idx < count; ++idx) {
    const FilmLayer& layer = layers[from_front ? idx : count - 1 - idx];
    const C n2 = layer.n * layer.n;
    const C q = NormalComponent(n2 - beta2);
    const double kd = k0 * layer.thickness_nm;
    const C delta = kd * q;
    const double a = delta.real();
    const double b = delta.imag();  // >= 0
    // exp(+i delta - b) = exp(i a - 2b) and exp(-i delta - b) = exp(-i a): both bounded by 1.
    const C ep = std::polar(std::exp(-2 * b), a);
    const C em = std::polar(1.0, -a);
    const C cos_d = 0.5 * (ep + em);         // cos(delta) exp(-b)
    const C sin_d = C(0, -0.5) * (ep - em);  // sin(delta) exp(-b)
    C sin_over_q;                            // sin(delta) / q exp(-b) = k d sinc(delta) exp(-b)
    if (std::abs(delta) < 1e-4) {
      const C d2 = delta * delta;
      sin_over_q = kd * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0)) * std::exp(-b);
    } else {
      sin_over_q = sin_d * std::conj(q) / std::norm(q);  // no __divdc3 call in the hot loop
    }
    const C q_sin = q * sin_d;
    // s: eta = q;  p: eta = N^2 / q.
    const Mat2 ls{cos_d, -kI * sin_over_q, -kI * q_sin, cos_d};
    const C inv_n2 = std::conj(n2) / std::norm(n2);
    const Mat2 lp{cos_d, -kI * q_sin * inv_n2, -kI * n2 * sin_over_q, cos_d};
    ms = Multiply(ms, ls);
    mp = Multiply(mp, lp);
    log_scale += b;
  }
  const double scale2 = std::exp(-2 * log_scale);  // |exp(-sum b)|^2, restores T

  const double q0 = n0 * cos_theta_i;
  const C n_out2 = n_out * n_out;
  const C q_out = NormalComponent(n_out2 - beta2);
  {
    // s: [B, C] = M [1, q_out]; eta_0 = q0.
    const C B = ms.a + ms.b * q_out;
    const C Cc = ms.c + ms.d * q_out;
    const C denom = q0 * B + Cc;
    const double norm_denom = std::norm(denom);
    out.R.s = std::norm(q0 * B - Cc) / norm_denom;
    out.T.s = 4 * q0 * q_out.real() / norm_denom * scale2;
  }
  {
    // p, in impedances Z = 1 / eta = q / N^2 (finite at grazing angles): [B, C] = M [Z_out, 1].
    const C z_out = q_out * std::conj(n_out2) / std::norm(n_out2);
    const double z0 = cos_theta_i / n0;
    const C B = mp.a * z_out + mp.b;
    const C Cc = mp.c * z_out + mp.d;
    const C denom = B + z0 * Cc;
    const double norm_denom = std::norm(denom);
    out.R.p = std::norm(B - z0 * Cc) / norm_denom;
    out.T.p = 4 * z0 * z_out.real() / norm_denom * scale2;
  }
  out.A = {1 - out.R.s - out.T.s, 1 - out.R.p - out.T.p};
  return out;
}

Status CheckThinFilm(C n_front, std::span<const FilmLayer> layers, C n_back, double lambda_nm,
                     StackSide side) {
  if (!(lambda_nm > 0) || !std::isfinite(lambda_nm)) {
    std::ostringstream os;
    os << "wavelength " << lambda_nm << " nm: expected a positive number";
    return Status::Error(os.str());
  }
  auto check_index = [](C n, const std::string& what) -> Status {
    if (!IsFiniteIndex(n)) return Status::Error(what + ": index " + IndexText(n) + " is not finite");
    if (n.imag() < 0) {
      return Status::Error(what + ": index " + IndexText(n) +
                           " has k < 0; absorbing media have N = n + ik with k >= 0");
    }
    if (n.real() < 0) return Status::Error(what + ": index " + IndexText(n) + " has n < 0");
    if (n == C(0, 0)) return Status::Error(what + ": index 0 is not a medium");
    return Status::Ok();
  };
  NACRE_RETURN_IF_ERROR(check_index(n_front, "front medium"));
  NACRE_RETURN_IF_ERROR(check_index(n_back, "back medium"));
  for (size_t i = 0; i < layers.size(); ++i) {
    const std::string what = "layer " + std::to_string(i + 1);
    NACRE_RETURN_IF_ERROR(check_index(layers[i].n, what));
    if (!(layers[i].thickness_nm >= 0) || !std::isfinite(layers[i].thickness_nm)) {
      std::ostringstream os;
      os << what << ": thickness " << layers[i].thickness_nm << " nm: expected a finite number >= 0";
      return Status::Error(os.str());
    }
  }
  const C n_in = side == StackSide::kFront ? n_front : n_back;
  if (n_in.imag() != 0 || !(n_in.real() > 0)) {
    return Status::Error(std::string(side == StackSide::kFront ? "front" : "back") +
                         " medium (the incident one): index " + IndexText(n_in) +
                         " absorbs; light must arrive through a lossless medium (k = 0)");
  }
  return Status::Ok();
}

// ---- ThinFilmStack --------------------------------------------------------------------------------------

StatusOr<ThinFilmStack> ThinFilmStack::Parse(std::string_view text) {
  const std::string example = "e.g. 1.5|TiO2_rutile:60|mica:300|TiO2_rutile:60|1.5";
  std::vector<std::string_view> parts;
  std::vector<size_t> offsets;  // 1-based column of each element
  size_t start = 0;
  while (true) {
    const size_t bar = text.find('|', start);
    const size_t end = bar == std::string_view::npos ? text.size() : bar;
    parts.push_back(text.substr(start, end - start));
    offsets.push_back(start + 1);
    if (bar == std::string_view::npos) break;
    start = bar + 1;
  }
  if (parts.size() < 2) {
    return Status::Error("stack '" + std::string(text) +
                         "': expected the incident and exit media and the layers between them, separated by "
                         "'|', " +
                         example);
  }
  auto where = [&](size_t i) {
    return "stack element " + std::to_string(i + 1) + " '" + std::string(parts[i]) + "' (character " +
           std::to_string(offsets[i]) + ")";
  };
  auto parse_end_medium = [&](size_t i, const char* role) -> StatusOr<Medium> {
    if (parts[i].find(':') != std::string_view::npos) {
      return Status::Error(where(i) + ": the " + role +
                           " medium is semi-infinite and takes no thickness; expected a medium, " + example);
    }
    StatusOr<Medium> m = ParseMedium(parts[i]);
    if (!m.ok()) return m.status().WithContext(where(i) + " (" + role + " medium)");
    return m;
  };
  NACRE_ASSIGN_OR_RETURN(Medium front, parse_end_medium(0, "incident"));
  NACRE_ASSIGN_OR_RETURN(Medium back, parse_end_medium(parts.size() - 1, "exit"));

  std::vector<Layer> layers;
  for (size_t i = 1; i + 1 < parts.size(); ++i) {
    const std::string_view part = parts[i];
    const size_t colon = part.rfind(':');
    if (colon == std::string_view::npos) {
      return Status::Error(where(i) + ": expected a layer MEDIUM:THICKNESS_NM, e.g. mica:300");
    }
    StatusOr<Medium> m = ParseMedium(part.substr(0, colon));
    if (!m.ok()) return m.status().WithContext(where(i));
    std::string_view thick = part.substr(colon + 1);
    while (!thick.empty() && thick.front() == ' ') thick.remove_prefix(1);
    while (!thick.empty() && thick.back() == ' ') thick.remove_suffix(1);
    double d = 0;
    const auto [ptr, ec] = std::from_chars(thick.data(), thick.data() + thick.size(), d);
    if (thick.empty() || ec != std::errc() || ptr != thick.data() + thick.size() || !std::isfinite(d) ||
        d < 0) {
      return Status::Error(where(i) + ": thickness '" + std::string(thick) +
                           "': expected a number of nanometres >= 0");
    }
    layers.push_back({*m, d});
  }
  return ThinFilmStack(front, std::move(layers), back);
}

std::string ThinFilmStack::ToString() const {
  std::ostringstream os;
  os << front_.ToString();
  for (const Layer& l : layers_) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof(buf), l.thickness_nm);
    os << "|" << l.medium.ToString() << ":" << std::string_view(buf, static_cast<size_t>(r.ptr - buf));
  }
  os << "|" << back_.ToString();
  return os.str();
}

void ThinFilmStack::LayersAt(double lambda_nm, std::vector<FilmLayer>* out) const {
  out->resize(layers_.size());
  for (size_t i = 0; i < layers_.size(); ++i) {
    (*out)[i] = {layers_[i].medium.Index(lambda_nm), layers_[i].thickness_nm};
  }
}

Status ThinFilmStack::Check(double lambda_nm, StackSide side) const {
  std::vector<FilmLayer> layers;
  LayersAt(lambda_nm, &layers);
  Status s = CheckThinFilm(front_.Index(lambda_nm), layers, back_.Index(lambda_nm), lambda_nm, side);
  if (!s.ok()) {
    std::ostringstream os;
    os << "stack '" << ToString() << "' at " << lambda_nm << " nm";
    return s.WithContext(os.str());
  }
  return s;
}

ThinFilmResult ThinFilmStack::Evaluate(double lambda_nm, double cos_theta_i, StackSide side) const {
  std::vector<FilmLayer> layers;
  LayersAt(lambda_nm, &layers);
  return ThinFilmRT(front_.Index(lambda_nm), layers, back_.Index(lambda_nm), lambda_nm, cos_theta_i, side);
}

bool ThinFilmStack::IsExtrapolated(double lambda_nm) const {
  if (front_.IsExtrapolated(lambda_nm) || back_.IsExtrapolated(lambda_nm)) return true;
  return std::any_of(layers_.begin(), layers_.end(),
                     [&](const Layer& l) { return l.medium.IsExtrapolated(lambda_nm); });
}

}  // namespace nacre
