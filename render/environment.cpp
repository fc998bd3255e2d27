#include "render/environment.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfStringAttribute.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <sstream>

#include "base/geometry.h"
#include "model/spectra/spectrum.h"

namespace nacre::render {
namespace {

// Direction of the centre of image coordinates (u, v) in [0, 1)^2, in the environment's own frame.
Vec3 DirectionAt(double u, double v) {
  const double theta = v * kPi, phi = (u - 0.5) * 2 * kPi;
  return {std::sin(theta) * std::sin(phi), std::cos(theta), -std::sin(theta) * std::cos(phi)};
}

Vec3 RotateY(const Vec3& d, double a) {
  const double c = std::cos(a), s = std::sin(a);
  return {c * d.x() + s * d.z(), d.y(), -s * d.x() + c * d.z()};
}

// Solid angle of a pixel of row j (all pixels of a row have the same).
double RowSolidAngle(int j, int width, int height) {
  return (2 * kPi / width) * (std::cos(j * kPi / height) - std::cos((j + 1) * kPi / height));
}

// Horizontal illuminance (cd/m^2 x sr = lux) of an image's upper hemisphere, at pixel centres.
double HorizontalIlluminance(int width, int height, const std::vector<float>& rgb) {
  double e = 0;
  for (int j = 0; j < height; ++j) {
    const double y = std::cos((j + 0.5) * kPi / height);
    if (y <= 0) continue;
    const double omega = RowSolidAngle(j, width, height);
    for (int i = 0; i < width; ++i) {
      const float* p = &rgb[(size_t(j) * width + i) * 3];
      e += Luminance({p[0], p[1], p[2]}) * y * omega;
    }
  }
  return e;
}

// A grey image from a function of direction (cd/m^2, D65 white), scaled.
template <typename F>
std::vector<float> GreyImage(int width, int height, F&& radiance) {
  std::vector<float> rgb(size_t(width) * height * 3);
  for (int j = 0; j < height; ++j)
    for (int i = 0; i < width; ++i) {
      const float v = static_cast<float>(radiance(DirectionAt((i + 0.5) / width, (j + 0.5) / height)));
      for (int c = 0; c < 3; ++c) rgb[(size_t(j) * width + i) * 3 + c] = v;
    }
  return rgb;
}

void Scale(std::vector<float>& rgb, double s) {
  for (float& x : rgb) x = static_cast<float>(x * s);
}

// A light booth: a dark room (walls and ceiling at 1, floor at 0.5) with four strip lights overhead,
// parallel to x, 400 times brighter, centred at 30° and 10° on either side of the zenith in the y-z plane,
// 3° wide and 0.7 long (|x| < 0.35 of the direction); scaled to kBoothIlluminanceLux on a horizontal plane.
std::vector<float> Booth(int width, int height) {
  auto rgb = GreyImage(width, height, [](const Vec3& d) {
    if (d.y() < 0) return 0.5;
    const double alpha = Degrees(std::atan2(d.z(), d.y()));
    for (double c : {-30.0, -10.0, 10.0, 30.0})
      if (std::abs(alpha - c) < 1.5 && std::abs(d.x()) < 0.35) return 400.0;
    return 1.0;
  });
  Scale(rgb, kBoothIlluminanceLux / HorizontalIlluminance(width, height, rgb));
  return rgb;
}

// The CIE standard general sky (ISO 15469:2004 / CIE S 011/E:2003), type 12, "CIE standard clear sky, low
// luminance turbidity": gradation a = -1, b = -0.32; indicatrix c = 10, d = -3, e = 0.45. Relative
// luminance f(chi) phi(Z), chi the angle to the sun and Z the zenith angle, with
// phi(Z) = 1 + a exp(b / cos Z) and f(chi) = 1 + c (exp(d chi) - exp(d pi / 2)) + e cos^2 chi. Scaled so that
// its horizontal illuminance is kSkyIlluminanceLux; below the horizon a grey ground of reflectance 0.2 lit
// by that sky (the sun's light is not added to the ground). D65 spectrum (grey RGB).
std::vector<float> Sky(int width, int height, const Vec3& sun) {
  const double a = -1, b = -0.32, c = 10, d = -3, e = 0.45;
  const Vec3 s = sun.normalized();
  auto rgb = GreyImage(width, height, [&](const Vec3& w) {
    if (w.y() <= 0) return 0.0;
    const double chi = std::acos(std::clamp(w.dot(s), -1.0, 1.0));
    const double gradation = 1 + a * std::exp(b / std::max(w.y(), 1e-6));
    const double indicatrix =
        1 + c * (std::exp(d * chi) - std::exp(d * kPi / 2)) + e * std::cos(chi) * std::cos(chi);
    return gradation * indicatrix;
  });
  Scale(rgb, kSkyIlluminanceLux / HorizontalIlluminance(width, height, rgb));
  const float ground = static_cast<float>(0.2 * kSkyIlluminanceLux / kPi);
  for (int j = 0; j < height; ++j)
    if (std::cos((j + 0.5) * kPi / height) <= 0)
      for (int i = 0; i < 3 * width; ++i) rgb[size_t(j) * width * 3 + i] = ground;
  return rgb;
}

}  // namespace

StatusOr<Environment> Environment::FromImage(int width, int height, std::vector<float> rgb,
                                             double rotation_deg) {
  if (width < 2 || height < 1 || width != 2 * height)
    return Status::Error("expected a latitude-longitude image twice as wide as high, got " +
                         std::to_string(width) + " x " + std::to_string(height));
  Environment env;
  env.width_ = width;
  env.height_ = height;
  env.rotation_rad_ = Radians(rotation_deg);
  for (size_t k = 0; k < rgb.size(); ++k) {
    if (!std::isfinite(rgb[k]))
      return Status::Error("pixel (" + std::to_string((k / 3) % width) + ", " +
                           std::to_string(k / 3 / width) + ") is not finite");
    rgb[k] = std::max(rgb[k], 0.0f);
  }
  env.texels_ = std::move(rgb);
  for (int c = 0; c < 3; ++c) {
    float m = env.texels_[size_t(c)];
    for (size_t k = size_t(c); k < env.texels_.size(); k += 3) m = std::min(m, env.texels_[k]);
    env.constant_[size_t(c)] = m;
  }
  std::vector<double> y(size_t(width) * height);
  for (size_t k = 0; k < y.size(); ++k) {
    const float* p = &env.texels_[k * 3];
    y[k] = Luminance({p[0] - env.constant_[0], p[1] - env.constant_[1], p[2] - env.constant_[2]});
  }
  env.Tabulate(std::move(y));
  return env;
}

void Environment::Tabulate(std::vector<double> y) {
  row_cdf_.assign(size_t(height_) + 1, 0);
  col_cdf_.assign(size_t(height_) * (width_ + 1), 0);
  pixel_p_.assign(size_t(height_) * width_, 0);
  for (int j = 0; j < height_; ++j) {
    const double omega = RowSolidAngle(j, width_, height_);
    double* cdf = &col_cdf_[size_t(j) * (width_ + 1)];
    for (int i = 0; i < width_; ++i) {
      const double w = y[size_t(j) * width_ + i] * omega;
      pixel_p_[size_t(j) * width_ + i] = w;
      cdf[i + 1] = cdf[i] + w;
    }
    row_cdf_[j + 1] = row_cdf_[j] + cdf[width_];
  }
  residual_total_ = row_cdf_[height_];
  if (residual_total_ > 0)
    for (double& p : pixel_p_) p /= residual_total_;
  pixel_y_ = std::move(y);
}

bool Environment::has_constant() const {
  return std::any_of(constant_.begin(), constant_.begin() + long(k_), [](double c) { return c > 0; });
}

LightValues Environment::White(double cd) const {
  LightValues w{};
  if (basis_.rgb())
    w[0] = w[1] = w[2] = cd;
  else
    w[0] = cd;  // the basis's first spectrum is D65
  return w;
}

StatusOr<Environment> Environment::Create(const LightSpec& light) {
  const EnvironmentSpec& e = light.environment;
  if (e.builtin == Builtin::kNone) return LoadEnvironmentExr(e.file, e.scale, e.rotation_deg);
  int w = 1024, h = 512;
  std::vector<float> rgb;
  if (e.builtin == Builtin::kUniform) {
    w = 8;
    h = 4;
    rgb.assign(size_t(w) * h * 3, static_cast<float>(e.radiance));
  } else if (e.builtin == Builtin::kBooth) {
    rgb = Booth(w, h);
  } else {
    rgb = Sky(w, h, light.sun.present ? light.sun.direction : SunSpec{}.direction);
  }
  Scale(rgb, e.scale);
  return FromImage(w, h, std::move(rgb), e.rotation_deg);
}

int LatLongPixel(const Vec3& world_dir, int width, int height, double rotation_rad) {
  const Vec3 d = RotateY(world_dir.normalized(), -rotation_rad);
  const double v = std::acos(std::clamp(d.y(), -1.0, 1.0)) / kPi;
  double u = 0.5 + std::atan2(d.x(), -d.z()) / (2 * kPi);
  u -= std::floor(u);
  const int i = std::min(width - 1, static_cast<int>(u * width));
  const int j = std::min(height - 1, static_cast<int>(v * height));
  return j * width + i;
}

int Environment::Pixel(const Vec3& world_dir) const {
  return LatLongPixel(world_dir, width_, height_, rotation_rad_);
}

LightValues Environment::Radiance(const Vec3& world_dir) const {
  const float* p = &texels_[size_t(Pixel(world_dir)) * k_];
  LightValues l{};
  for (size_t c = 0; c < k_; ++c) l[c] = p[c];
  return l;
}

Environment::Sample Environment::SampleResidual(double u1, double u2) const {
  const double t = u1 * residual_total_;
  int j = static_cast<int>(std::upper_bound(row_cdf_.begin() + 1, row_cdf_.end(), t) - row_cdf_.begin()) - 1;
  j = std::clamp(j, 0, height_ - 1);
  while (j > 0 && row_cdf_[j + 1] == row_cdf_[j]) --j;
  const double row_w = row_cdf_[j + 1] - row_cdf_[j];
  const double fj = row_w > 0 ? std::clamp((t - row_cdf_[j]) / row_w, 0.0, 1.0) : 0.5;
  const double* cdf = &col_cdf_[size_t(j) * (width_ + 1)];
  const double tc = u2 * cdf[width_];
  int i = static_cast<int>(std::upper_bound(cdf + 1, cdf + width_ + 1, tc) - cdf) - 1;
  i = std::clamp(i, 0, width_ - 1);
  while (i > 0 && cdf[i + 1] == cdf[i]) --i;
  const double pix_w = cdf[i + 1] - cdf[i];
  const double fi = pix_w > 0 ? std::clamp((tc - cdf[i]) / pix_w, 0.0, 1.0) : 0.5;
  // Uniform in solid angle inside the pixel: the longitude uniform, cos(theta) uniform.
  const double c0 = std::cos(j * kPi / height_), c1 = std::cos((j + 1) * kPi / height_);
  const double cos_t = c0 + (c1 - c0) * fj, sin_t = std::sqrt(std::max(0.0, 1 - cos_t * cos_t));
  const double phi = ((i + fi) / width_ - 0.5) * 2 * kPi;
  const Vec3 local(sin_t * std::sin(phi), cos_t, -sin_t * std::cos(phi));
  Sample s;
  s.dir = RotateY(local, rotation_rad_);
  const size_t k = size_t(j) * width_ + i;
  s.pdf = pixel_p_[k] / RowSolidAngle(j, width_, height_);
  const float* p = &texels_[k * k_];
  s.residual = {};
  for (size_t c = 0; c < k_; ++c) s.residual[c] = p[c] - constant_[c];
  s.luminance = pixel_y_[k];
  return s;
}

namespace {

std::string OneLine(const std::exception& e) {
  std::string what = e.what();
  std::replace(what.begin(), what.end(), '\n', ' ');
  return what;
}

// The data window's size, refused unless a latitude-longitude image within the size limit.
Status CheckLatLong(const std::string& path, const Imf::Header& header, int* width, int* height) {
  const Imath::Box2i dw = header.dataWindow();
  *width = dw.max.x - dw.min.x + 1;
  *height = dw.max.y - dw.min.y + 1;
  if (*width != 2 * *height)
    return Status::Error(path + ": " + std::to_string(*width) + " x " + std::to_string(*height) +
                         " is not a latitude-longitude image; expected a width twice the height");
  if (double(*width) * *height > double(kMaxImageSide) * kMaxImageSide)
    return Status::Error(path + ": " + std::to_string(*width) + " x " + std::to_string(*height) +
                         " is larger than the limit of " + std::to_string(kMaxImageSide) + " x " +
                         std::to_string(kMaxImageSide / 2));
  return Status::Ok();
}

// The emissive channels of the Spectral OpenEXR layout, sorted by wavelength (an EXR lists its channels
// in the order of their names, which is not that of the wavelengths: "S0.1000nm" before "S0.380nm").
struct SpectralChannel {
  double nm;
  std::string name;
};
StatusOr<std::vector<SpectralChannel>> SpectralChannels(const std::string& path,
                                                        const Imf::ChannelList& list) {
  std::vector<SpectralChannel> out;
  for (auto it = list.begin(); it != list.end(); ++it) {
    const std::string name = it.name();
    if (name.rfind("S0.", 0) != 0) continue;  // RGB, polarisation (S1-S3), reflective (T), anything else
    const std::optional<double> nm = ParseSpectralChannelName(name);
    if (!nm)
      return Status::Error(path + ": channel " + name +
                           " is not a Spectral OpenEXR emissive channel; expected "
                           "S0.<wavelength>nm with a decimal comma, such as S0.550,000000nm");
    out.push_back({*nm, name});
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const SpectralChannel& a, const SpectralChannel& b) { return a.nm < b.nm; });
  for (size_t i = 1; i < out.size(); ++i)
    if (out[i].nm == out[i - 1].nm)
      return Status::Error(path + ": channels " + out[i - 1].name + " and " + out[i].name +
                           " have the same wavelength; expected one channel per wavelength");
  return out;
}

}  // namespace

StatusOr<Environment> LoadSpectralEnvironment(const std::string& path, double scale, double rotation_deg);

StatusOr<Environment> LoadEnvironmentExr(const std::string& path, double scale, double rotation_deg) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    return Status::Error(path + ": is a directory; expected a file");
  if (!std::filesystem::exists(path, ec)) return Status::Error(path + ": cannot open the file");
  int width = 0, height = 0;
  std::vector<float> rgb;
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    NACRE_ASSIGN_OR_RETURN(auto spectral, SpectralChannels(path, header.channels()));
    if (!spectral.empty()) return LoadSpectralEnvironment(path, scale, rotation_deg);
    for (const char* c : {"R", "G", "B"})
      if (header.channels().findChannel(c) == nullptr)
        return Status::Error(path + ": no " + c +
                             " channel and no spectral channels; expected an RGB OpenEXR "
                             "image or a spectral one (S0.<wavelength>nm channels, Spectral OpenEXR)");
    if (Status st = CheckLatLong(path, header, &width, &height); !st.ok()) return st;
    const Imath::Box2i dw = header.dataWindow();
    rgb.assign(size_t(width) * height * 3, 0);
    Imf::FrameBuffer fb;
    const size_t xs = 3 * sizeof(float), ys = xs * width;
    char* base = reinterpret_cast<char*>(rgb.data()) - (dw.min.x * xs + dw.min.y * ys);
    fb.insert("R", Imf::Slice(Imf::FLOAT, base, xs, ys));
    fb.insert("G", Imf::Slice(Imf::FLOAT, base + sizeof(float), xs, ys));
    fb.insert("B", Imf::Slice(Imf::FLOAT, base + 2 * sizeof(float), xs, ys));
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
  } catch (const std::exception& e) {
    return Status::Error(path + ": cannot read the OpenEXR image: " + OneLine(e));
  }
  Scale(rgb, scale);
  auto env = Environment::FromImage(width, height, std::move(rgb), rotation_deg);
  if (!env.ok()) return env.status().WithContext(path);
  return env;
}

namespace {

// A spectral image's header against the paint model's grid: its units, and wavelengths covering the grid's.
Status CheckSpectralHeader(const std::string& path, const Imf::Header& header,
                           const std::vector<SpectralChannel>& ch, const std::vector<double>& grid) {
  const auto num = [](double v) {
    std::ostringstream o;
    o << v;
    return o.str();
  };
  const auto* units = header.findTypedAttribute<Imf::StringAttribute>("emissiveUnits");
  if (units != nullptr && units->value() != "W.m^-2.sr^-1")
    return Status::Error(
        path + ": emissiveUnits is '" + units->value() +
        "'; expected 'W.m^-2.sr^-1' (spectral radiance per nm, the Spectral OpenEXR layout's)");
  if (ch.front().nm > grid.front() || ch.back().nm < grid.back())
    return Status::Error(path + ": the spectral channels cover " + num(ch.front().nm) + "-" +
                         num(ch.back().nm) + " nm; expected at least " + num(grid.front()) + "-" +
                         num(grid.back()) + " nm, the paint model's wavelengths");
  return Status::Ok();
}

// Each node of the grid between two of the file's wavelengths (linear interpolation: lo and t), and the
// factor from W m^-2 sr^-1 nm^-1 to the light's units (D65 of 1 cd/m^2 is 1), with the scene's scale.
struct GridResampling {
  std::vector<size_t> lo;
  std::vector<double> t, to_light;
  Eigen::VectorXd d65;
};

GridResampling ResampleOntoGrid(const std::vector<SpectralChannel>& ch, const std::vector<double>& grid,
                                double scale) {
  const size_t nw = grid.size(), nc = ch.size();
  GridResampling rs;
  rs.lo.resize(nw);
  rs.t.resize(nw);
  rs.to_light.resize(nw);
  rs.d65 = Eigen::VectorXd::Zero(Eigen::Index(nw));
  for (size_t l = 0; l < nw; ++l) {
    size_t a = 0;
    while (a + 2 < nc && ch[a + 1].nm <= grid[l]) ++a;
    rs.lo[l] = a;
    rs.t[l] = (grid[l] - ch[a].nm) / (ch[a + 1].nm - ch[a].nm);
    rs.d65(Eigen::Index(l)) = D65RadiancePerCandela(grid[l]);
    rs.to_light[l] = scale / rs.d65(Eigen::Index(l));
  }
  return rs;
}

// A spectral image's rows, read in bands so that only a band of the file's channels is held at a time.
class SpectralRows {
 public:
  SpectralRows(Imf::InputFile& file, const std::string& path, const std::vector<SpectralChannel>& ch,
               const GridResampling& rs, int width, int height, const Imath::Box2i& dw)
      : file_(file),
        path_(path),
        ch_(ch),
        rs_(rs),
        width_(width),
        height_(height),
        dw_(dw),
        band_(int(std::clamp<size_t>((size_t(1) << 22) / (size_t(width) * ch.size()), 1, size_t(height)))),
        buf_(size_t(band_) * width * ch.size()),
        q_(Eigen::Index(rs.lo.size()), width) {}

  int width() const { return width_; }
  int height() const { return height_; }
  // The current row's texels on the grid, one a column.
  const Eigen::MatrixXd& q() const { return q_; }

  // Every row in turn into q(), then row(j); an error for a value that is not finite.
  template <typename Row>
  Status Read(Row&& row) {
    const size_t nc = ch_.size(), nw = rs_.lo.size();
    for (int j0 = 0; j0 < height_; j0 += band_) {
      const int j1 = std::min(height_, j0 + band_);
      Imf::FrameBuffer fb;
      const size_t xs = nc * sizeof(float), ys = xs * width_;
      char* base = reinterpret_cast<char*>(buf_.data()) - (dw_.min.x * xs + size_t(dw_.min.y + j0) * ys);
      for (size_t c = 0; c < nc; ++c)
        fb.insert(ch_[c].name, Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xs, ys));
      file_.setFrameBuffer(fb);
      file_.readPixels(dw_.min.y + j0, dw_.min.y + j1 - 1);
      for (int j = j0; j < j1; ++j) {
        for (int i = 0; i < width_; ++i) {
          const float* v = &buf_[(size_t(j - j0) * width_ + i) * nc];
          for (size_t c = 0; c < nc; ++c)
            if (!std::isfinite(v[c]))
              return Status::Error(path_ + ": pixel (" + std::to_string(i) + ", " + std::to_string(j) +
                                   ") channel " + ch_[c].name + " is not finite");
          for (size_t l = 0; l < nw; ++l) {  // negative radiance taken as 0, as in an RGB image
            const double a = std::max(v[rs_.lo[l]], 0.0f), b = std::max(v[rs_.lo[l] + 1], 0.0f);
            q_(Eigen::Index(l), i) = ((1 - rs_.t[l]) * a + rs_.t[l] * b) * rs_.to_light[l];
          }
        }
        row(j);
      }
    }
    return Status::Ok();
  }

 private:
  Imf::InputFile& file_;
  const std::string& path_;
  const std::vector<SpectralChannel>& ch_;
  const GridResampling& rs_;
  int width_, height_;
  Imath::Box2i dw_;
  int band_;
  std::vector<float> buf_;
  Eigen::MatrixXd q_;
};

// Pass 1: the smallest spectrum and the Gram matrix of the texels in radiance, weighted by solid angle.
Status GatherSpectra(SpectralRows& rows, const Eigen::VectorXd& d65, Eigen::VectorXd* cmin,
                     Eigen::MatrixXd* gram) {
  const Eigen::Index nw = d65.size();
  *cmin = Eigen::VectorXd::Constant(nw, std::numeric_limits<double>::infinity());
  *gram = Eigen::MatrixXd::Zero(nw, nw);
  return rows.Read([&](int j) {
    *cmin = cmin->cwiseMin(rows.q().rowwise().minCoeff());
    const Eigen::MatrixXd r = d65.asDiagonal() * rows.q();
    gram->noalias() += RowSolidAngle(j, rows.width(), rows.height()) * r * r.transpose();
  });
}

// The basis, orthonormal in radiance: D65, the smallest spectrum, then the leading principal components
// of what those two leave, until the residual is below kBasisResidual or there are kMaxLightChannels.
std::vector<Eigen::VectorXd> OrthonormalLightBasis(const Eigen::VectorXd& d65, const Eigen::VectorXd& cmin,
                                                   const Eigen::MatrixXd& gram, double total) {
  const Eigen::Index nw = d65.size();
  std::vector<Eigen::VectorXd> e;
  const auto add = [&](Eigen::VectorXd v) {
    const double norm = v.norm();
    for (const Eigen::VectorXd& u : e) v -= u.dot(v) * u;
    if (v.norm() > 1e-6 * norm && norm > 0) e.push_back(v.normalized());
  };
  add(d65);
  add(d65.cwiseProduct(cmin));
  Eigen::MatrixXd proj = Eigen::MatrixXd::Identity(nw, nw);
  double captured = 0;
  for (const Eigen::VectorXd& u : e) {
    proj -= u * u.transpose();
    captured += u.dot(gram * u);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(proj * gram * proj);
  for (Eigen::Index j = nw - 1; j >= 0 && e.size() < kMaxLightChannels; --j) {
    if (total - captured <= kBasisResidual * kBasisResidual * total || eig.eigenvalues()(j) <= 1e-12 * total)
      break;
    captured += eig.eigenvalues()(j);
    add(eig.eigenvectors().col(j));
  }
  return e;
}

// Stored relative to D65 (B_k = |d65| e_k / d65, so that B_0 = 1 and a texel of D65 at 1 cd/m^2 has the
// coefficients (1, 0, ...)) into spectra; returns the rows of the coefficients a_k = e_k . (d65 q) / |d65|.
Eigen::MatrixXd StoreBasis(const std::vector<Eigen::VectorXd>& e, const Eigen::VectorXd& d65,
                           std::vector<double>* spectra) {
  const size_t k_count = e.size(), nw = size_t(d65.size());
  const double s = d65.norm();
  Eigen::MatrixXd proj_rows = Eigen::MatrixXd::Zero(Eigen::Index(k_count), Eigen::Index(nw));
  spectra->resize(k_count * nw);
  for (size_t k = 0; k < k_count; ++k)
    for (size_t l = 0; l < nw; ++l) {
      proj_rows(Eigen::Index(k), Eigen::Index(l)) = e[k](Eigen::Index(l)) * d65(Eigen::Index(l)) / s;
      (*spectra)[k * nw + l] = k == 0 ? 1.0 : s * e[k](Eigen::Index(l)) / d65(Eigen::Index(l));
    }
  return proj_rows;
}

// Pass 2: the coefficients (as stored, in float) into texels, each texel's luminance less the constant's
// (cmin's) into y (>= 0: the texel is at least the smallest spectrum everywhere), and into *err the
// solid-angle-weighted squared radiance error of the texels' reconstruction from the stored basis spectra.
Status ProjectTexels(SpectralRows& rows, const Eigen::MatrixXd& proj_rows, const std::vector<double>& spectra,
                     const Eigen::VectorXd& d65, const Eigen::VectorXd& cmin, const std::vector<double>& wy,
                     std::vector<float>* texels, std::vector<double>* y, double* err) {
  const size_t k_count = size_t(proj_rows.rows());
  const int width = rows.width(), height = rows.height();
  const Eigen::Map<const Eigen::MatrixXd> basis(spectra.data(), d65.size(), Eigen::Index(k_count));
  const Eigen::Map<const Eigen::VectorXd> ybar(wy.data(), d65.size());
  const double y_min = ybar.dot(cmin);
  texels->resize(size_t(width) * height * k_count);
  y->assign(size_t(width) * height, 0.0);
  *err = 0;
  return rows.Read([&](int j) {
    const Eigen::MatrixXd& q = rows.q();
    const Eigen::MatrixXd a = proj_rows * q;
    double row_err = 0;
    Eigen::VectorXd af = Eigen::VectorXd::Zero(Eigen::Index(k_count));
    for (int i = 0; i < width; ++i) {
      const size_t px = size_t(j) * width + i;
      for (size_t k = 0; k < k_count; ++k) {
        (*texels)[px * k_count + k] = static_cast<float>(a(Eigen::Index(k), i));
        af(Eigen::Index(k)) = (*texels)[px * k_count + k];
      }
      row_err += (d65.cwiseProduct(q.col(i) - basis * af)).squaredNorm();
      (*y)[px] = std::max(0.0, ybar.dot(q.col(i)) - y_min);
    }
    *err += RowSolidAngle(j, width, height) * row_err;
  });
}

}  // namespace

// The basis of a spectral image (docs/render.md, "Spectral environments"). Its texels are read twice, in
// bands of rows, so that only K numbers a texel are kept, whatever the file's number of wavelengths:
// once for their smallest spectrum and their Gram matrix, once for their coefficients and the residual.
StatusOr<Environment> LoadSpectralEnvironment(const std::string& path, double scale, double rotation_deg) {
  const std::vector<double> grid = WavelengthGrid::Default().nm();
  Environment env;
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    const std::vector<SpectralChannel> ch = SpectralChannels(path, header.channels()).value();
    if (Status st = CheckSpectralHeader(path, header, ch, grid); !st.ok()) return st;
    int width = 0, height = 0;
    if (Status st = CheckLatLong(path, header, &width, &height); !st.ok()) return st;
    const GridResampling rs = ResampleOntoGrid(ch, grid, scale);
    SpectralRows rows(file, path, ch, rs, width, height, header.dataWindow());
    Eigen::VectorXd cmin;
    Eigen::MatrixXd gram;
    if (Status st = GatherSpectra(rows, rs.d65, &cmin, &gram); !st.ok()) return st;
    const double total = gram.trace();
    const std::vector<Eigen::VectorXd> e = OrthonormalLightBasis(rs.d65, cmin, gram, total);
    env.basis_.nm = grid;
    const Eigen::MatrixXd proj_rows = StoreBasis(e, rs.d65, &env.basis_.spectra);
    env.width_ = width;
    env.height_ = height;
    env.k_ = e.size();
    env.rotation_rad_ = Radians(rotation_deg);
    const Eigen::VectorXd a_min = proj_rows * cmin;
    for (size_t k = 0; k < e.size(); ++k) env.constant_[k] = a_min(Eigen::Index(k));
    const std::vector<double> wy = LuminanceWeights(grid);
    std::vector<double> y;
    double err = 0;
    if (Status st =
            ProjectTexels(rows, proj_rows, env.basis_.spectra, rs.d65, cmin, wy, &env.texels_, &y, &err);
        !st.ok())
      return st;
    env.basis_.residual = total > 0 ? std::sqrt(err / total) : 0;
    env.Tabulate(std::move(y));
  } catch (const std::exception& e) {
    return Status::Error(path + ": cannot read the OpenEXR image: " + OneLine(e));
  }
  return env;
}

}  // namespace nacre::render
