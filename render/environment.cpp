#include "render/environment.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "model/core/geometry.h"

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
    const double indicatrix = 1 + c * (std::exp(d * chi) - std::exp(d * kPi / 2)) + e * std::cos(chi) * std::cos(chi);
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

StatusOr<Environment> Environment::FromImage(int width, int height, std::vector<float> rgb, double rotation_deg) {
  if (width < 2 || height < 1 || width != 2 * height)
    return Status::Error("expected a latitude-longitude image twice as wide as high, got " + std::to_string(width) +
                         " x " + std::to_string(height));
  Environment env;
  env.width_ = width;
  env.height_ = height;
  env.rotation_rad_ = Radians(rotation_deg);
  for (size_t k = 0; k < rgb.size(); ++k) {
    if (!std::isfinite(rgb[k]))
      return Status::Error("pixel (" + std::to_string((k / 3) % width) + ", " + std::to_string(k / 3 / width) +
                           ") is not finite");
    rgb[k] = std::max(rgb[k], 0.0f);
  }
  env.rgb_ = std::move(rgb);
  for (int c = 0; c < 3; ++c) {
    float m = env.rgb_[c];
    for (size_t k = c; k < env.rgb_.size(); k += 3) m = std::min(m, env.rgb_[k]);
    env.constant_[c] = m;
  }
  env.row_cdf_.assign(height + 1, 0);
  env.col_cdf_.assign(size_t(height) * (width + 1), 0);
  env.pixel_p_.assign(size_t(height) * width, 0);
  for (int j = 0; j < height; ++j) {
    const double omega = RowSolidAngle(j, width, height);
    double* cdf = &env.col_cdf_[size_t(j) * (width + 1)];
    for (int i = 0; i < width; ++i) {
      const float* p = &env.rgb_[(size_t(j) * width + i) * 3];
      const double w = Luminance({p[0] - env.constant_[0], p[1] - env.constant_[1], p[2] - env.constant_[2]}) * omega;
      env.pixel_p_[size_t(j) * width + i] = w;
      cdf[i + 1] = cdf[i] + w;
    }
    env.row_cdf_[j + 1] = env.row_cdf_[j] + cdf[width];
  }
  env.residual_total_ = env.row_cdf_[height];
  if (env.residual_total_ > 0)
    for (double& p : env.pixel_p_) p /= env.residual_total_;
  return env;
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

int Environment::Pixel(const Vec3& world_dir) const {
  const Vec3 d = RotateY(world_dir.normalized(), -rotation_rad_);
  const double v = std::acos(std::clamp(d.y(), -1.0, 1.0)) / kPi;
  double u = 0.5 + std::atan2(d.x(), -d.z()) / (2 * kPi);
  u -= std::floor(u);
  const int i = std::min(width_ - 1, static_cast<int>(u * width_));
  const int j = std::min(height_ - 1, static_cast<int>(v * height_));
  return j * width_ + i;
}

Rgb3 Environment::Radiance(const Vec3& world_dir) const {
  const float* p = &rgb_[size_t(Pixel(world_dir)) * 3];
  return {p[0], p[1], p[2]};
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
  const float* p = &rgb_[k * 3];
  s.residual = {p[0] - constant_[0], p[1] - constant_[1], p[2] - constant_[2]};
  return s;
}

StatusOr<Environment> LoadEnvironmentExr(const std::string& path, double scale, double rotation_deg) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return Status::Error(path + ": is a directory; expected a file");
  if (!std::filesystem::exists(path, ec)) return Status::Error(path + ": cannot open the file");
  int width = 0, height = 0;
  std::vector<float> rgb;
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    for (const char* c : {"R", "G", "B"})
      if (header.channels().findChannel(c) == nullptr)
        return Status::Error(path + ": no " + c + " channel; expected an RGB OpenEXR image");
    const Imath::Box2i dw = header.dataWindow();
    width = dw.max.x - dw.min.x + 1;
    height = dw.max.y - dw.min.y + 1;
    if (width != 2 * height)
      return Status::Error(path + ": " + std::to_string(width) + " x " + std::to_string(height) +
                           " is not a latitude-longitude image; expected a width twice the height");
    if (double(width) * height > double(kMaxImageSide) * kMaxImageSide)
      return Status::Error(path + ": " + std::to_string(width) + " x " + std::to_string(height) +
                           " is larger than the limit of " + std::to_string(kMaxImageSide) + " x " +
                           std::to_string(kMaxImageSide / 2));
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
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    return Status::Error(path + ": cannot read the OpenEXR image: " + what);
  }
  Scale(rgb, scale);
  auto env = Environment::FromImage(width, height, std::move(rgb), rotation_deg);
  if (!env.ok()) return env.status().WithContext(path);
  return env;
}

}  // namespace nacre::render
