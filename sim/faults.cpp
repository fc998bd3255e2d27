#include "sim/faults.h"

#include <charconv>
#include <cmath>
#include <sstream>

namespace nacre::sim {
namespace {

bool ParseNumber(const std::string& text, double* out) {
  if (text.empty()) return false;
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(begin, end, *out);
  return ec == std::errc() && ptr == end && std::isfinite(*out);
}

Status TokenError(const std::string& token, const std::string& what) {
  // Appended piecewise: g++ 12 warns (-Wrestrict, a known false positive) on chained operator+ here.
  std::string m = "--faults: token '";
  m.append(token).append("': ").append(what);
  return Status::Error(m);
}

}  // namespace

const std::vector<std::string>& AxisNames() {
  static const std::vector<std::string> names = {"theta_i", "phi_i", "theta_o", "phi_o"};
  return names;
}

StatusOr<FaultSpec> ParseFaultSpec(const std::string& spec) {
  FaultSpec f;
  if (spec.empty() || spec == "none") return f;
  std::stringstream ss(spec);
  std::string token;
  bool seen_disconnect = false;
  while (std::getline(ss, token, ',')) {
    if (token.empty()) return TokenError(token, "empty token (two commas in a row, or a trailing comma)");
    const size_t eq = token.find('=');
    if (eq == std::string::npos) return TokenError(token, "expected key=value");
    const std::string key = token.substr(0, eq);
    const std::string value = token.substr(eq + 1);
    double v = 0;
    auto probability = [&](double* field) -> Status {
      if (!ParseNumber(value, &v) || v < 0 || v > 1)
        return TokenError(token, key + " must be a probability in [0, 1]");
      *field = v;
      return Status::Ok();
    };
    auto time = [&](double* field) -> Status {
      if (!ParseNumber(value, &v) || v < 0) return TokenError(token, key + " must be a time >= 0 in seconds");
      *field = v;
      return Status::Ok();
    };
    if (key == "corrupt") {
      NACRE_RETURN_IF_ERROR(probability(&f.corrupt));
    } else if (key == "drop") {
      NACRE_RETURN_IF_ERROR(probability(&f.drop));
    } else if (key == "dup") {
      NACRE_RETURN_IF_ERROR(probability(&f.dup));
    } else if (key == "latency_ms") {
      if (!ParseNumber(value, &v) || v < 0 || v > 60000)
        return TokenError(token, "latency_ms must be a number of milliseconds in [0, 60000]");
      f.latency_ms = v;
    } else if (key == "disconnect_at_s") {
      if (seen_disconnect) return TokenError(token, "disconnect_at_s given twice");
      seen_disconnect = true;
      NACRE_RETURN_IF_ERROR(time(&f.disconnect_at_s));
    } else if (key == "disconnect_every_s") {
      NACRE_RETURN_IF_ERROR(time(&f.disconnect_every_s));
      // A period of zero would disconnect at every tick: the host could never send a request.
      if (f.disconnect_every_s < 0.1)
        return TokenError(token, "disconnect_every_s must be a period >= 0.1 s");
    } else if (key == "lamp_fail_at_s") {
      NACRE_RETURN_IF_ERROR(time(&f.lamp_fail_at_s));
    } else if (key == "overtemp_at_s") {
      NACRE_RETURN_IF_ERROR(time(&f.overtemp_at_s));
    } else if (key == "stall") {
      const size_t colon = value.find(':');
      if (colon == std::string::npos) return TokenError(token, "expected stall=AXIS:DEG");
      const std::string axis = value.substr(0, colon);
      StallFault s;
      s.axis = -1;
      static const char* const kProtocolNames[] = {"source_zenith", "source_azimuth", "detector_zenith",
                                                   "detector_azimuth"};
      for (size_t i = 0; i < AxisNames().size(); ++i) {
        if (axis == AxisNames()[i] || axis == kProtocolNames[i] || axis == std::to_string(i)) {
          s.axis = static_cast<int>(i);
        }
      }
      if (s.axis < 0) {
        std::string what = "unknown axis '";
        what.append(axis).append("' (expected 0-3 or ");
        for (size_t i = 0; i < AxisNames().size(); ++i) what.append(i ? ", " : "").append(AxisNames()[i]);
        return TokenError(token, what.append(")"));
      }
      if (!ParseNumber(value.substr(colon + 1), &s.deg) || std::abs(s.deg) > 360)
        return TokenError(token, "stall angle must be a number of degrees in [-360, 360]");
      f.stalls.push_back(s);
    } else {
      std::string what = "unknown key '";
      what.append(key).append(
          "' (expected corrupt, drop, dup, latency_ms, disconnect_at_s, disconnect_every_s, stall, "
          "lamp_fail_at_s, overtemp_at_s)");
      return TokenError(token, what);
    }
  }
  if (!spec.empty() && spec.back() == ',') return TokenError("", "trailing comma");
  return f;
}

std::string FaultSpec::ToString() const {
  std::ostringstream os;
  os.precision(17);
  bool first = true;
  auto sep = [&]() -> std::ostream& {
    if (!first) os << ',';
    first = false;
    return os;
  };
  auto add = [&](const char* key, double v) { sep() << key << "=" << v; };
  if (corrupt > 0) add("corrupt", corrupt);
  if (drop > 0) add("drop", drop);
  if (dup > 0) add("dup", dup);
  if (latency_ms > 0) add("latency_ms", latency_ms);
  if (disconnect_at_s != kNever) add("disconnect_at_s", disconnect_at_s);
  if (disconnect_every_s != kNever) add("disconnect_every_s", disconnect_every_s);
  for (const StallFault& s : stalls) {
    sep() << "stall=" << AxisNames()[static_cast<size_t>(s.axis)] << ":" << s.deg;
  }
  if (lamp_fail_at_s != kNever) add("lamp_fail_at_s", lamp_fail_at_s);
  if (overtemp_at_s != kNever) add("overtemp_at_s", overtemp_at_s);
  const std::string out = os.str();
  return out.empty() ? "none" : out;
}

}  // namespace nacre::sim
